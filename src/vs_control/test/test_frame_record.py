"""The experiment's record: fixed in size at the start, values by frame, bad rows refused."""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest

from vs_control.frame_record import RECENT_FRAMES, FrameSeries, SampleRecord


def test_centroids_before_the_start_are_kept_when_inside_the_span() -> None:
    rec = FrameSeries(5)
    rec.add(99, 1.0)  # before the experiment's first frame: not in its span
    rec.add(101, 2.0)
    assert rec.has(101) and rec and rec.latest == 101
    rec.start(100)
    assert not rec.has(99) and rec.has(101) and not rec.has(100)
    rec.add(104, 4.0)
    rec.add(105, 5.0)  # past the span: only `latest` moves
    assert rec.latest == 105 and rec.received == 4
    np.testing.assert_array_equal(rec.values, [math.nan, 2.0, math.nan, math.nan, 4.0])
    got = rec.at(np.array([99, 101, 104, 105]))
    np.testing.assert_array_equal(got, [math.nan, 2.0, 4.0, math.nan])
    assert math.isnan(rec.get(100)) and rec.get(104) == 4.0


def test_a_frame_received_twice_keeps_its_last_value() -> None:
    rec = FrameSeries(3)
    rec.start(0)
    rec.add(1, 1.0)
    rec.add(1, 3.0)
    assert rec.get(1) == 3.0


def test_the_window_before_the_start_is_bounded() -> None:
    rec = FrameSeries(2)
    for frame in range(3 * RECENT_FRAMES):
        rec.add(frame, float(frame))
    assert len(rec.recent) == RECENT_FRAMES
    assert rec.has(3 * RECENT_FRAMES - 1) and not rec.has(0)


def test_an_empty_record_is_refused() -> None:
    with pytest.raises(ValueError, match="at least one frame"):
        FrameSeries(0)


def test_rows_past_the_plan_are_refused() -> None:
    rec = SampleRecord(2, 2)
    rec.append(0.0, 1.0)
    rec.append(0.01, 2.0)
    with pytest.raises(ValueError, match="holds 2 frames"):
        rec.append(0.02, 3.0)
    np.testing.assert_array_equal(rec.column(1), [1.0, 2.0])


def test_recording_a_long_run_allocates_nothing_per_frame() -> None:
    """300 000 frames (10 min at 500 frames/s): the Python heap after the run is within
    64 KiB of where it was after the allocation (lists and dicts took about 170 B a frame,
    51 MB)."""
    n = 300_000
    tracemalloc.start()
    try:
        rec, cen = SampleRecord(n, 2), FrameSeries(n + 1)
        cen.start(0)
        before = tracemalloc.get_traced_memory()[0]
        for k in range(n):
            rec.append(k / 500.0, 0.001 * k)
            cen.add(k, 2.0 * k)
        grown = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    assert grown < 64 * 1024
    assert rec.n == n and cen.get(n - 1) == 2.0 * (n - 1)
