"""The model-health monitor on recorded servo runs of the offline rig (issue 25's case):
200 frames/s, the deadbeat (step), the 2 px excitation on, the camera's exposure halving
(1.0 to 0.5) mid-run; replayed from the bag as `vs analyze monitor` does.

Measured (seed 0): the change at 6.3 s is flagged by the window 6 to 9 s (2.7 s after it;
the window 5 to 8 s, 1.7 s of it after the change, still fits at 0.45 of noise) and named by
the first window from that one's end on, 9 to 12 s (5.7 s after the change): exposure,
fraction 0.503; 57 windows of an unchanged 60 s run: no alarm, largest noise ratio 0.33
(limit 1.60).
"""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from vs_analysis.monitor_bag import main_monitor, monitor_bag
from vs_control.excitation import servo_excitation
from vs_control.servo import ServoSettings, build_controller
from vs_experiments.offline import ServoRun, sim_model, simulate_servo, write_servo_bag
from vs_model.effects import EncoderQuantization
from vs_model.modelfile import builtin, save

FS = 200.0
SETTINGS = ServoSettings(frame_rate=FS, reference="step")
# the design model as the rig's identification gives it: the paper's, K_I, the 2000-count encoder
DESIGN = replace(builtin("paper", FS), interaction_gain=100.0).with_effect(
    EncoderQuantization(counts=2000)
)
CHANGE_S = 6.3  # off the period grid: a window straddles it
DETECTION_S = 4.0  # a window (3 s) and a hop (1 s)


def servo(seconds: float, change_s: float | None = None) -> ServoRun:
    excite = servo_excitation(build_controller(SETTINGS), FS)
    halved = sim_model(FS, ["exposure:fraction=0.5"])
    switches = ((change_s, halved),) if change_s is not None else ()
    return simulate_servo(
        sim_model(FS), SETTINGS, [], seconds, excitation=excite, switches=switches
    )


def test_the_halved_exposure_is_flagged_and_named_from_the_bag(tmp_path):
    write_servo_bag(servo(13.0, CHANGE_S), tmp_path / "servo")
    replay = monitor_bag(tmp_path / "servo", DESIGN, 3.0)
    before = [w for w in replay.windows if w.end_s <= CHANGE_S]
    after = [w for w in replay.windows if w.start_s >= CHANGE_S]
    assert len(before) >= 2 and all(w.fits for w in before)
    assert after and not any(w.fits for w in after)
    flagged = next(w for w in replay.windows if not w.fits)
    assert flagged.end_s - CHANGE_S <= DETECTION_S, flagged
    last = replay.windows[-1]
    assert last.effect == "exposure" and last.params is not None
    assert last.params["fraction"] == pytest.approx(0.5, rel=0.1)


def test_a_long_unchanged_run_raises_no_alarm(tmp_path):
    write_servo_bag(servo(60.0), tmp_path / "servo")
    save(DESIGN, tmp_path / "design.yaml")
    out = tmp_path / "monitor.json"
    code = main_monitor(
        tmp_path / "servo", str(tmp_path / "design.yaml"), str(out), tmp_path / "rep"
    )
    assert code == 0
    windows = json.loads(out.read_text())["windows"]
    assert len(windows) == 57  # from 1 s to 60 s, windows of 3 s every second
    assert set(windows[0]) == {"start_s", "end_s", "fits", "noise_ratio", "effect", "params"}
    alarms = [w for w in windows if not w["fits"]]
    assert alarms == []
    assert (tmp_path / "rep" / "monitor.png").stat().st_size > 10_000
