"""The monitor's /diagnostics values and its model offers, without ROS."""

import pytest

from vs_analysis.monitor import WindowVerdict
from vs_model.errors import ModelError
from vs_model.modelfile import builtin
from vs_monitor.status import model_of_yaml, model_yaml, verdict_status


def test_before_a_verdict_the_status_says_what_it_waits_for():
    level, message, values = verdict_status(None, 3.0, "collecting the first window")
    assert (level, message, values) == ("ok", "collecting the first window", {"window_s": "3"})


def test_a_fitting_window_is_ok_and_names_no_effect():
    level, message, values = verdict_status(WindowVerdict(1.0, 4.0, True, 0.33, 1.6), 3.0, "")
    assert level == "ok" and values["fits"] == "true" and values["noise_ratio"] == "0.33"
    assert "effect" not in values and values["window_start_s"] == "1"


def test_a_window_that_does_not_fit_names_the_effect_and_its_parameters():
    v = WindowVerdict(6.0, 9.0, False, 25.2, 1.77, "exposure", {"fraction": 0.5506})
    level, message, values = verdict_status(v, 3.0, "")
    assert level == "warn" and message == "the design model no longer fits: exposure fraction=0.551"
    assert values["fits"] == "false" and values["effect"] == "exposure"
    assert values["param.fraction"] == "0.5506"
    assert "sd.fraction" not in values  # no uncertainty given: none said


def test_the_named_parameters_carry_their_uncertainty_where_the_fit_gives_one():
    v = WindowVerdict(
        6.0, 9.0, False, 25.2, 1.77, "delay", {"seconds": 0.0013, "x": 1.0},
        uncertainty={"seconds": 2.5e-5, "x": None},
    )
    values = verdict_status(v, 3.0, "")[2]
    assert values["sd.seconds"] == "2.5e-05" and "sd.x" not in values


def test_an_offer_round_trips_and_bad_yaml_gets_one_line():
    model = builtin("paper", 200.0)
    assert (
        model_of_yaml(model_yaml(model), "offered")
        .describe()
        .endswith(model.describe().split(" at ", 1)[1])
    )
    with pytest.raises(ModelError, match="not YAML"):
        model_of_yaml("effects: [", "offered")
    with pytest.raises(ModelError, match="mapping"):
        model_of_yaml("- 1", "offered")
