"""Timing figures every node reports: missing frames between stamps, latency percentiles."""

import numpy as np
import pytest

from vs_common.diagnostics import LatencyWindow, StampGaps, diagnostic_array


def test_gaps_count_the_frames_missing_at_the_stream_period():
    g = StampGaps()
    t = np.arange(20) * 0.002  # 500 frames/s
    kept = np.delete(t, [5, 6, 7, 12])  # three dropped in a row, then one
    assert [g.add(x) for x in kept].count(0) == len(kept) - 2
    assert g.missing == 4 and g.period == pytest.approx(0.002)


def test_one_stamp_off_the_grid_does_not_become_the_period():
    """Was: the smallest step was the period, so one stamp 0.1 periods after its frame made
    every later step count 9 frames missing."""
    g = StampGaps()
    t = list(np.arange(40) * 0.002)
    t.insert(20, t[19] + 0.0002)  # off the grid
    n = [g.add(x) for x in t]
    assert g.missing == 0 and sum(n) == 0
    assert g.period == pytest.approx(0.002)
    g.add(t[-1] + 0.006)  # two frames lost after it: still counted
    assert g.missing == 2


def test_a_known_period_counts_from_the_first_step():
    g = StampGaps(period=0.001)
    for x in (0.0, 0.003, 0.004):
        g.add(x)
    assert g.missing == 2 and g.period == 0.001


def test_repeated_and_older_stamps_are_repeats_not_gaps():
    g = StampGaps()
    for x in (0.0, 0.01, 0.01, 0.005, 0.02):
        g.add(x)
    assert (g.missing, g.repeats) == (0, 2)


def test_latency_window_percentiles_in_ms():
    w = LatencyWindow(size=100)
    for v in np.linspace(0.001, 0.002, 101):  # the oldest value falls out of the window
        w.add(float(v))
    s = w.summary()
    assert float(s["latency_p50_ms"]) == pytest.approx(1.505, abs=1e-3)
    assert float(s["latency_max_ms"]) == pytest.approx(2.0)
    assert w.count == 101 and LatencyWindow().summary() == {}


def test_diagnostic_array_names_the_node_and_carries_the_values():
    arr = diagnostic_array("/left/sim", "on schedule", {"frames_dropped": 3}, level="warn")
    (st,) = arr.status
    assert st.name == "/left/sim" and st.level == b"\x01"
    assert [(kv.key, kv.value) for kv in st.values] == [("frames_dropped", "3")]


def test_the_whole_runs_percentiles_outlive_the_window():
    """10 000 latencies: 99 % at 1 ms, the last 1 % at 20 ms; a window of the last 100 sees
    only the 20 ms ones, the run's p50 is 1 ms and its p99 1 ms (the 99th percentile is the
    last of the 1 ms values), both within one 10 us bin; a latency past 1 s or below 0 is
    counted at the ends."""
    w = LatencyWindow(size=100)
    for i in range(10_000):
        w.add(0.001 if i < 9_900 else 0.020)
    s = w.summary()
    assert float(s["latency_p50_ms"]) == pytest.approx(20.0)
    assert float(s["latency_run_p50_ms"]) == pytest.approx(1.0, abs=0.011)
    assert float(s["latency_run_p99_ms"]) == pytest.approx(1.0, abs=0.011)
    assert s["latency_run_count"] == "10000"
    w.add(0.020)  # now over 1 % of the run is at 20 ms
    assert w.run_percentiles((99.0,))[0] == pytest.approx(0.020, abs=1.1e-5)
    w.add(5.0)
    w.add(-1.0)  # a stamp in the future (another clock): the first bin, never an error
    assert w.run_percentiles((100.0,))[0] == pytest.approx(1.0, abs=1.1e-5)
    assert np.isnan(LatencyWindow().run_percentiles()).all()


def test_the_runs_percentiles_never_exceed_its_max():
    """Latencies below one 10 us bin (lockstep: the node's clock is the sim's): a bin's upper
    edge would report p50 = 0.010 ms above a max of 0.003 ms; the max bounds them."""
    w = LatencyWindow()
    for _ in range(50):
        w.add(3e-6)
    s = w.summary()
    assert s["latency_run_p50_ms"] == s["latency_run_p99_ms"] == s["latency_max_ever_ms"] == "0.003"


def test_grid_slots_count_each_frame_instant_once():
    """Drives for frames 0..9 at 500 frames/s shifted by a 6 ms actuation delay, frame 3's
    twice, frame 5's missing, a stop stamped between two instants and a NaN: 9 instants."""
    from vs_common.diagnostics import GridSlots

    g = GridSlots(0.002)
    t0 = 1797450000.006
    got = [g.add(t0 + k * 0.002) for k in (0, 1, 2, 3, 3, 4, 6, 7, 8, 9)]
    assert got.count(True) == 9 and got[4] is False
    assert g.add(t0 + 0.0071) is False and g.add(float("nan")) is False
    assert (g.distinct, g.repeats, g.off_grid) == (9, 1, 2)
    assert (g.span, g.holes) == (10, 1)  # frame 5's
    assert g.add(t0 - 0.002) is False and g.off_grid == 3  # before the first: start-up
    assert g.add(t0 + 4000 * 0.002) and g.distinct == 10  # far ahead: the bitmap grows
    assert (g.span, g.holes) == (4001, 3991)


def test_a_stray_far_future_stamp_does_not_hide_the_gaps_after_it():
    """Was: the stray stamp stayed `last`: every later image counted as a repeat, none
    missing."""
    from vs_common.diagnostics import StampGaps

    gaps = StampGaps()
    for k in range(5):
        gaps.add(k * 0.01)
    gaps.add(1e9)
    for k in range(5, 5 + StampGaps.RESYNC):
        gaps.add(k * 0.01)
    gaps.add(0.13)  # then 0.15: one frame missing
    assert gaps.add(0.15) == 1 and gaps.missing == 1
