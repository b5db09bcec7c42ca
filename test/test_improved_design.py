"""The end of the workflow: a controller designed from the diagnosed model works on the rig
where the paper model's controller fails (a 4 ms delay hidden in the simulated rig)."""

from __future__ import annotations

import pytest

from vs_analysis.compare import measure
from vs_analysis.diagnose import diagnose
from vs_control.identification import SteppedSine
from vs_control.servo import ServoSettings
from vs_experiments.offline import sim_model, simulate_ident, simulate_servo, write_bag
from vs_experiments.reproduce import metrics
from vs_model.modelfile import builtin, save


def test_deadbeat_from_the_improved_model_settles_where_the_paper_one_diverges(tmp_path):
    rig = sim_model(100.0, ["delay:seconds=0.004"])
    write_bag(simulate_ident(rig, SteppedSine.default(100.0, amplitudes=(0.1,))), tmp_path / "b")
    result = diagnose(measure(tmp_path / "b"), builtin("paper", 100.0))
    improved = result.improved
    assert improved.effect("delay")["seconds"] == pytest.approx(0.004, rel=0.05)
    save(improved, tmp_path / "improved.yaml")
    steps = [0.2, 10.0, 0.7, 0.0]
    paper = metrics(simulate_servo(rig, ServoSettings("deadbeat", "paper", 100.0), steps, 1.2))
    better = metrics(
        simulate_servo(
            rig, ServoSettings("deadbeat", str(tmp_path / "improved.yaml"), 100.0), steps, 1.2
        )
    )
    assert all(m["settling_s"] is None for m in paper)  # 4 ms > the 0.36 T delay margin
    assert all(m["settling_s"] is not None and m["settling_s"] < 0.1 for m in better)
