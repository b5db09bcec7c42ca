"""The model-health monitor on a synthetic servo run: a proportional visual loop on the paper's
integrator at 200 frames/s with a 1 px odd multisine on its reference and 0.04 px of tracker
noise, its camera's exposure halving mid-run."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from vs_analysis.frequency import AnalysisError
from vs_analysis.monitor import (
    ExcitedLines,
    MonitorReplay,
    ServoSeries,
    WindowVerdict,
    find_lines,
    monitor,
)
from vs_model.modelfile import builtin

FS = 200.0
PERIOD = 200  # frames: lines of 1 Hz
LINES = (1, 3, 7, 9, 11, 15)
DETECTION = (5, 13)
K_I = 100.0
DESIGN = replace(builtin("paper", FS), interaction_gain=K_I)  # exposure: the whole frame


def excitation(amplitude: float = 1.0, seed: int = 0) -> np.ndarray:
    """One period of an odd multisine on LINES, `amplitude` px peak."""
    rng = np.random.default_rng(seed)
    spectrum = np.zeros(PERIOD // 2 + 1, complex)
    spectrum[list(LINES)] = np.exp(1j * rng.uniform(0, 2 * math.pi, len(LINES)))
    x = np.fft.irfft(spectrum, PERIOD)
    return x * (amplitude / np.max(np.abs(x)))


def servo_run(seconds: float, change_s: float = math.inf, seed: int = 1) -> ServoSeries:
    """u_k = g (r_k - y_k) on x' = K_M u (ZOH): the centroid of an exposure of a T ending at
    the sample is K_I (x_k - a T K_M u_{k-1} / 2); a = 1, then 0.5 from change_s on."""
    n = int(round(seconds * FS))
    t_frame, k_m = 1.0 / FS, DESIGN.motor_velocity_gain
    gain = 0.5 / DESIGN.loop_gain
    ref = 320.0 + np.resize(excitation(), n)
    rng = np.random.default_rng(seed)
    x, u_prev = 3.2, 0.0
    enc, cen, cmd = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        a = 1.0 if k / FS < change_s else 0.5
        y = K_I * (x - a * t_frame * k_m * u_prev / 2.0) + rng.normal(0.0, 0.04)
        u = gain * (ref[k] - y)
        enc[k], cen[k], cmd[k] = x, y, u
        x += t_frame * k_m * u
        u_prev = u
    return ServoSeries(FS, cen, enc, cmd, ref)


GIVEN = ExcitedLines(PERIOD, LINES, DETECTION, 0)


def test_the_excited_lines_are_found_from_the_reference():
    run = servo_run(6.0)
    found = find_lines(run.reference)
    assert (found.period, found.lines, found.detection) == (PERIOD, LINES, DETECTION)
    with pytest.raises(AnalysisError, match="no reference"):
        monitor(replace(run, reference=None), DESIGN)


def test_an_unchanged_run_fits_in_every_window():
    replay = monitor(servo_run(20.0), DESIGN, 3.0, lines=GIVEN, name_effects=False)
    assert len(replay.windows) == 17  # from 1 s (one transient period), a window a period
    assert all(w.fits for w in replay.windows)
    assert max(w.noise_ratio for w in replay.windows) < 0.5 * replay.windows[0].threshold


def test_the_halved_exposure_is_flagged_from_the_first_window_after_it():
    replay = monitor(servo_run(16.0, change_s=8.0), DESIGN, 3.0, name_effects=False)
    before = [w for w in replay.windows if w.end_s <= 8.0]
    after = [w for w in replay.windows if w.start_s >= 8.0]
    assert before and all(w.fits for w in before)
    assert after and not any(w.fits for w in after)
    flagged = next(w for w in replay.windows if not w.fits)
    assert flagged.end_s - 8.0 <= 3.0  # within a window of the change
    assert min(w.noise_ratio for w in after) > 2.0 * flagged.threshold
    assert replay.changes() == [flagged.start_s]


def test_a_window_that_does_not_fit_names_the_exposure_and_its_new_value():
    # one window after the change: one diagnosis
    replay = monitor(servo_run(6.5, change_s=1.0), DESIGN, 3.0, hop_s=5.0, lines=GIVEN)
    (w,) = replay.windows
    assert not w.fits and w.effect == "exposure"
    assert w.params is not None and w.params["fraction"] == pytest.approx(0.5, rel=0.1)
    assert w.diagnosis is not None and w.diagnosis.candidates[0].effect == "exposure"


def test_the_json_holds_exactly_the_windows_keys():
    fits = WindowVerdict(1.0, 4.0, True, 0.3, 1.6)
    off = WindowVerdict(2.0, 5.0, False, 30.0, 1.6, "exposure", {"fraction": 0.5})
    replay = MonitorReplay((fits, off), 3.0, 1.0, GIVEN, FS)
    doc = json.loads(json.dumps(replay.to_json()))
    assert doc == {
        "windows": [
            {
                "start_s": 1.0,
                "end_s": 4.0,
                "fits": True,
                "noise_ratio": 0.3,
                "effect": None,
                "params": None,
            },
            {
                "start_s": 2.0,
                "end_s": 5.0,
                "fits": False,
                "noise_ratio": 30.0,
                "effect": "exposure",
                "params": {"fraction": 0.5},
            },
        ]
    }


def test_a_window_shorter_than_two_periods_is_refused():
    with pytest.raises(AnalysisError, match="fewer than 2 periods"):
        monitor(servo_run(4.0), DESIGN, 1.5, lines=GIVEN)


def test_frames_the_loop_lost_are_filled_and_a_command_sent_but_unheard_is_refused():
    from vs_analysis.frequency import AnalysisError
    from vs_analysis.monitor import filled_window

    k = np.arange(100.0)
    enc, cen, cmd = np.sin(0.1 * k), 100.0 * np.sin(0.1 * k - 0.05), np.cos(0.1 * k)
    e, c, u = (x.copy() for x in (enc, cen, cmd))
    e[10], c[20], c[30], u[30] = np.nan, np.nan, np.nan, np.nan  # frame 30 never made
    fe, fc, fu = filled_window(e, c, u)
    assert fe[10] == pytest.approx(enc[10], abs=1e-4) and fc[20] == pytest.approx(cen[20], abs=1e-2)
    assert fu[30] == cmd[29]  # held: the actuator held the last command
    u[40] = np.nan  # its centroid came: the command was sent, what was applied is unknown
    with pytest.raises(AnalysisError, match="command missing"):
        filled_window(e, c, u)
    c[50:56] = np.nan  # 6 % of the window
    with pytest.raises(AnalysisError, match="too many centroid"):
        filled_window(e, c, cmd)
    e[0] = np.nan
    with pytest.raises(AnalysisError, match="encoder"):
        filled_window(e, cen, cmd)


def test_a_window_in_which_the_reference_steps_is_left_out():
    from vs_analysis.monitor import check_periodic

    period = np.sin(2 * np.pi * np.arange(50) / 50)
    reference = np.tile(period, 3) + 120.0
    reference[60] = np.nan  # a frame the loop never saw
    check_periodic(reference, 50)
    reference[100:] += 10.0  # the operator moves the target
    with pytest.raises(AnalysisError, match="stepped"):
        check_periodic(reference, 50)
