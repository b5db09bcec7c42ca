"""Random-phase odd multisines: the lines, the detection lines, the crest factor, the length."""

from __future__ import annotations

import numpy as np
import pytest

from vs_control.identification import SteppedSine
from vs_control.multisine import odd_multisine
from vs_model.errors import ModelError


def test_odd_lines_in_the_band_a_quarter_left_out_and_nothing_else_excited():
    m = odd_multisine(200.0, 1.0, 40.0, 0.1, periods=4, realisations=3, seed=5)
    assert m.period == 200 and m.f0 == 1.0
    odd = set(range(1, 40, 2))
    assert set(m.lines) | set(m.detection) == odd and not set(m.lines) & set(m.detection)
    assert len(m.detection) == 5 and 1 in m.lines  # one in each group of four, never the first
    for x in m.one_periods:
        power = np.abs(np.fft.rfft(x)) ** 2
        excited = power[list(m.lines)]
        assert np.allclose(excited, excited[0], rtol=1e-9)  # flat amplitude spectrum
        others = np.delete(power, list(m.lines))
        assert np.max(others) < 1e-20 * excited[0]  # even and detection lines: nothing


def test_peak_is_the_amplitude_and_the_crest_factor_is_low():
    m = odd_multisine(100.0, 1.0, 20.0, 0.1, realisations=4, seed=1)
    assert all(np.max(np.abs(x)) == pytest.approx(0.1) for x in m.one_periods)
    assert max(m.crest_factors()) < 2.0  # random phases alone: about 3; a sine: 1.41


def test_realisations_differ_and_a_seed_repeats_them():
    a = odd_multisine(100.0, 1.0, 20.0, 0.1, seed=3)
    b = odd_multisine(100.0, 1.0, 20.0, 0.1, seed=3)
    assert np.array_equal(a.reference(), b.reference())
    assert not np.allclose(a.one_periods[0], a.one_periods[1])


def test_the_record_is_periodic_from_its_start_and_a_fifth_of_the_stepped_sine():
    """Each realisation's transient is its period's tail, so the record is periodic from its
    first frame; the default plan for 1 to 20 Hz at 100 frames/s takes 440 frames against the
    stepped sine's 2516 (the node's default plan: 20 frequencies, 2 + 5 periods)."""
    m = odd_multisine(100.0, 1.0, 20.0, 0.1)
    r = m.reference()
    assert r.size == m.frames == 2 * (20 + 2 * 100)
    first = r[: m.realisation_frames]
    assert np.allclose(first[: m.realisation_frames - 100], first[100:])
    stepped = SteppedSine(100.0, tuple(np.round(np.linspace(0.01, 0.2, 20) * 100, 6)), (0.1,))
    assert stepped.reference().size == 2516
    assert m.frames / stepped.reference().size == pytest.approx(0.175, abs=1e-3)


@pytest.mark.parametrize(
    ("args", "says"),
    [
        ((100.0, 0.0, 20.0, 0.1), "the band must lie in"),
        ((100.0, 1.0, 60.0, 0.1), "the band must lie in"),
        ((100.0, 1.0, 20.0, 0.0), "amplitude must be > 0"),
    ],
)
def test_bad_plans_are_one_line(args, says):
    with pytest.raises(ModelError, match=says):
        odd_multisine(*args)
