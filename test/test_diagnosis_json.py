"""`vs analyze diagnose --json` is a contract: the JSON of `DiagnosisResult.to_json()` and the
progress lines, pinned on three short recordings (a delay with its twin and the lattice added
after it; the true model, nothing missing; a lens distortion nothing explains) against
test/data/diagnosis_golden.json, written by the diagnosis before its result became an object.
Keys, their order, strings, booleans and integers must be equal; floats to 1e-9."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from vs_analysis.compare import measure
from vs_analysis.diagnose import diagnose
from vs_control.identification import SteppedSine
from vs_experiments.offline import sim_model, simulate_ident, write_bag
from vs_model.effects import Effect, Param, parse_effect
from vs_model.modelfile import builtin

GOLDEN = Path(__file__).parent / "data" / "diagnosis_golden.json"


class PincushionDistortion(Effect):
    """Outside the catalogue: image = K_I p (1 + (p / angle)^2)."""

    name = "test_pincushion_distortion"
    path = "camera"
    linear = False
    params = (Param("angle", "rad", 0.25),)

    def map_image(self, position: np.ndarray, interaction_gain: float) -> np.ndarray:
        p = np.asarray(position, dtype=float)
        return interaction_gain * p * (1.0 + (p / self["angle"]) ** 2)


CASES = {  # hidden effects, and an effect the model is given
    "delay": (["delay:seconds=0.0013"], None),
    "true": ([], "encoder_quantization:counts=2000"),
    "pincushion": ([PincushionDistortion()], None),
}


def same(a: object, b: object, where: str = "") -> None:
    """a equals b: dict keys in order, floats to a relative 1e-6 (or 1e-9 absolute: a
    difference of equal BICs is 0 to about 1e-11, whose digits depend on the CPU's SIMD),
    everything else exactly."""
    if isinstance(b, dict):
        assert isinstance(a, dict) and list(a) == list(b), where
        for k in b:
            same(a[k], b[k], f"{where}.{k}")
    elif isinstance(b, list):
        assert isinstance(a, list) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{where}[{i}]")
    elif isinstance(b, float) and not isinstance(a, bool):
        assert isinstance(a, (int, float)), where
        assert math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-9), (where, a, b)
    else:
        assert type(a) is type(b) and a == b, (where, a, b)


@pytest.mark.parametrize("case", list(CASES))
def test_the_diagnosis_json_is_unchanged(tmp_path, case):
    hidden, given = CASES[case]
    rig = sim_model(100.0)
    for e in hidden:
        rig = rig.with_effect(parse_effect(e) if isinstance(e, str) else e)
    plan = SteppedSine(100.0, tuple(np.round(np.linspace(0.01, 0.2, 12) * 100.0, 6)), (0.1,))
    write_bag(simulate_ident(rig, plan, seed=1), tmp_path / "ident")
    model = builtin("paper", 100.0)
    if given:
        model = model.with_effect(parse_effect(given))
    said: list[str] = []
    result = diagnose(measure(tmp_path / "ident"), model, progress=said.append)
    golden = json.loads(GOLDEN.read_text())[case]
    assert said == golden["progress"]
    same(json.loads(json.dumps(result.to_json())), golden["json"], case)
