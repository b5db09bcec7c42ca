"""The live monitor (vs_analysis.monitor_live) fed a servo run sample by sample, as the monitor
node is: the same verdicts as the replay of the whole run (vs_analysis.monitor), with frames
lost on the way filled in. The run is issue 25's case on the offline rig: 200 frames/s, the
deadbeat (step), the 2 px excitation, the exposure halving at 6.3 s."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from vs_analysis.frequency import AnalysisError
from vs_analysis.monitor import ExcitedLines, ServoSeries, monitor
from vs_analysis.monitor_live import LiveMonitor, judge_window, new_judge
from vs_control.excitation import servo_excitation
from vs_control.servo import build_controller
from vs_experiments.offline import sim_model, simulate_servo

from .test_monitor_recordings import CHANGE_S, DESIGN, FS, SETTINGS

ORIGIN = 1.7e9  # a wall-clock stamp of the excitation's frame 0, s


@functools.cache
def _run():
    excite = servo_excitation(build_controller(SETTINGS), FS)
    halved = sim_model(FS, ["exposure:fraction=0.5"])
    run = simulate_servo(
        sim_model(FS), SETTINGS, [], 13.0, excitation=excite, switches=((CHANGE_S, halved),)
    )
    return run, ExcitedLines.from_metadata(excite.metadata())


def _feed(run, lines, lost=()):
    live = LiveMonitor(FS, lines, ORIGIN, 3.0)
    judge, verdicts, left_out = new_judge(DESIGN, FS), [], []
    for k in range(run.stamp.size):
        t = ORIGIN + k / FS
        for role, series in (("centroid", run.centroid), ("encoder", run.encoder)):
            if (role, k) not in lost:
                live.add(role, t, float(series[k]))
        if ("command", k) not in lost:
            live.add("command", t, float(run.command[k]))
        due = live.due()
        if due is not None:
            try:
                verdicts.append(judge_window(judge, due, lines))
            except AnalysisError:
                left_out.append(due.first / FS)
    return left_out, verdicts


@functools.cache
def _whole():
    return _feed(*_run())[1]


def test_fed_live_it_gives_the_replays_verdicts():
    run, lines = _run()
    replay = monitor(
        ServoSeries(FS, run.centroid, run.encoder, run.command), DESIGN, 3.0, lines=lines
    )
    left_out, verdicts = _feed(run, lines)
    assert left_out == []
    # the replay's last window ends with the run: live, its command would come after it
    windows = replay.windows[:-1]
    assert [(v.start_s, v.fits) for v in verdicts] == [(w.start_s, w.fits) for w in windows]
    np.testing.assert_allclose(
        [v.noise_ratio for v in verdicts], [w.noise_ratio for w in windows], rtol=1e-9
    )
    assert verdicts[-1].effect == "exposure"
    assert verdicts[-1].params["fraction"] == pytest.approx(0.5, rel=0.1)


def test_frames_lost_on_the_way_are_filled_in_and_a_window_with_too_many_is_left_out():
    run, lines = _run()
    lost = {("centroid", 450), ("encoder", 451), ("encoder", 801)}
    lost |= {("centroid", k) for k in range(1500, 1540)}  # 40 frames: over 5 % of 600
    left_out, verdicts = _feed(run, lost=lost, lines=lines)
    whole = _whole()
    assert left_out == [5.0, 6.0, 7.0]  # the windows holding frames 1500 to 1539
    kept = {v.start_s for v in verdicts}
    assert {v.start_s for v in whole} - kept == {5.0, 6.0, 7.0}
    before = [(a.fits, b.fits) for a, b in zip(verdicts, whole) if a.start_s < 4.0]
    assert before and all(a == b for a, b in before)


def test_two_percent_of_the_frames_lost_at_random_change_no_verdict():
    """A loaded host loses frames: 2 % of the centroids and encoder readings lost at random
    are filled in, and every window gives the verdict of the whole run (largest noise ratio
    before the change 0.31, as without loss). A command lost while its centroid came leaves
    its windows out: it was sent, and held in its place it gives 11 times the noise."""
    run, lines = _run()
    rng = np.random.default_rng(3)
    lost = {
        (role, int(k))
        for role in ("centroid", "encoder")
        for k in np.nonzero(rng.random(run.stamp.size) < 0.02)[0]
    }
    lost.add(("command", 1001))
    lost.discard(("centroid", 1001))
    left_out, verdicts = _feed(run, lines, lost)
    whole = _whole()
    by_start = {v.start_s: v for v in whole}
    assert {v.start_s for v in whole} - {v.start_s for v in verdicts} >= {3.0, 4.0}
    assert len(verdicts) + len(left_out) == len(whole)
    assert all(v.fits == by_start[v.start_s].fits for v in verdicts)
    assert max(v.noise_ratio for v in verdicts if v.end_s <= CHANGE_S) < 0.5


def test_a_sample_stamped_far_ahead_is_refused_and_the_windows_go_on():
    """A bad stamp an hour ahead would make every window due at once and blind the monitor
    until the loop caught up; refused (counted), the verdicts are the whole run's."""
    run, lines = _run()
    live = LiveMonitor(FS, lines, ORIGIN, 3.0)
    judge, verdicts = new_judge(DESIGN, FS), []
    for k in range(1200):
        t = ORIGIN + k / FS
        live.add("centroid", t, float(run.centroid[k]))
        live.add("encoder", t, float(run.encoder[k]))
        live.add("command", t, float(run.command[k]))
        if k == 500:
            live.add("command", t + 3600.0, 0.0)
        due = live.due()
        if due is not None:
            verdicts.append(judge_window(judge, due, lines))
    assert live.refused == 1
    assert [v.start_s for v in verdicts] == [v.start_s for v in _whole() if v.end_s < 6.0]
