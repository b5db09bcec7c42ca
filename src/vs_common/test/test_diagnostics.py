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
