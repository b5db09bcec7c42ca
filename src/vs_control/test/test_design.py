"""The `vs design` contract as a pure function."""

import pytest

from vs_control.design import DesignRequest, design, design_json
from vs_model.errors import ModelError
from vs_model.modelfile import builtin


def test_json_contract_fields():
    m = builtin("paper", 100.0).with_loop_gain(2.0)
    req = DesignRequest("deadbeat", reference="ramp")
    data = design_json(design(m, req), m, req, builtin("paper-no-camera").with_loop_gain(2.0))
    assert data["S"][0] == 1.0 and data["S"] == pytest.approx([1.0, -0.25, -0.75])
    assert data["R"] == pytest.approx([1.25, -0.75]) and data["T"] == data["R"]
    assert data["stable"] and data["settling_samples"] == 3 and data["gain"] == 2.0
    assert all(p["abs"] < 1e-4 for p in data["poles"])
    assert data["evaluated_on"]["stable"] is False


def test_unknown_kind():
    with pytest.raises(ModelError, match="unknown controller"):
        design(builtin("paper"), DesignRequest("lqg"))
