"""The best linear approximation from multisine records: the FRF within its uncertainty, the
noise and the distortion levels, the detection-line verdict, the layout found from the data."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from vs_analysis.frequency import AnalysisError
from vs_analysis.multisine import Layout, bla, find_layout

N, P, M, T = 100, 4, 4, 20
LINES = (1, 3, 7, 9, 11, 15, 17, 19)
DETECTION = (5, 13)
B, A = [0.0, 0.5], [1.0, -0.5]  # G(z) = 0.5 z^-1 / (1 - 0.5 z^-1)


def excitation(seed: int = 0) -> np.ndarray:
    """M realisations of a random-phase multisine on LINES: T frames of tail, P periods."""
    rng = np.random.default_rng(seed)
    parts = []
    for _ in range(M):
        spectrum = np.zeros(N // 2 + 1, complex)
        spectrum[list(LINES)] = np.exp(2j * np.pi * rng.uniform(size=len(LINES)))
        x = np.fft.irfft(spectrum, N)
        x *= 1.0 / np.max(np.abs(x))
        parts += [x[N - T :], np.tile(x, P)]
    return np.concatenate(parts)


LAYOUT = Layout(N, LINES, DETECTION, P, tuple(r * (T + P * N) + T for r in range(M)))


def system(u, odd=0.0, even=0.0, noise=0.0, seed=1):
    """y = G u + odd (G u)^3 + even (G u)^2 + white noise of sd `noise`."""
    x = signal.lfilter(B, A, u)
    y = x + odd * x**3 + even * x**2
    return y + noise * np.random.default_rng(seed).standard_normal(y.size)


def true_frf(layout: Layout) -> np.ndarray:
    return signal.freqz(B, A, worN=2 * np.pi * np.asarray(layout.lines) / layout.period)[1]


def test_a_linear_system_gives_its_frf_within_the_noise_and_the_verdict_linear():
    u = excitation()
    got = bla(u, system(u, noise=0.01), LAYOUT, fs=100.0)
    assert got.verdict == "linear"
    err = np.abs(got.frf - true_frf(LAYOUT))
    assert np.all(err < 4 * got.sd_noise), (err, got.sd_noise)  # within its uncertainty
    assert np.allclose(got.f_hz, np.asarray(LINES) * 1.0)
    # the noise level the scatter gives: sd 0.01 white in the time domain, a line of one
    # period's DFT (scaled 1/N) has variance 0.01^2 / N, a realisation's average over P
    assert got.noise_odd_db == pytest.approx(10 * np.log10(0.01**2 / N / P), abs=1.0)


@pytest.mark.parametrize(
    ("odd", "even", "verdict"),
    [(0.3, 0.0, "odd"), (0.0, 0.3, "even"), (0.3, 0.3, "odd and even"), (0.0, 0.0, "linear")],
)
def test_the_detection_lines_say_which_nonlinearity(odd, even, verdict):
    """A cube shows at the odd lines left out, a square at the even lines, both at both."""
    u = excitation(seed=2)
    got = bla(u, system(u, odd=odd, even=even, noise=0.002), LAYOUT, fs=100.0)
    assert got.verdict == verdict, got.nonlinearity()
    if odd:
        assert got.level_odd_db > got.noise_odd_db + 10.0


def test_the_realisations_scatter_holds_the_nonlinear_distortion():
    """With a cube the realisation-to-realisation sd exceeds the noise's (the stochastic
    nonlinear distortion of the BLA); without one they agree."""
    u = excitation(seed=4)
    nl = bla(u, system(u, odd=0.5, noise=0.002), LAYOUT, fs=100.0)
    lin = bla(u, system(u, noise=0.002), LAYOUT, fs=100.0)
    assert np.mean(nl.sd_total) > 5 * np.mean(nl.sd_noise)
    assert np.mean(lin.sd_total) < 2 * np.mean(lin.sd_noise)


def test_the_layout_is_found_from_the_reference_alone():
    found = find_layout(excitation(seed=6))
    assert found == LAYOUT


@pytest.mark.parametrize(
    ("x", "says"),
    [
        (np.random.default_rng(0).standard_normal(1000), "no periodic excitation"),
        (np.cos(2 * np.pi * np.arange(400) * np.c_[1, 2].T / 100).sum(0), "not an odd multisine"),
    ],
)
def test_what_is_not_a_multisine_is_said_in_one_line(x, says):
    with pytest.raises(AnalysisError, match=says):
        find_layout(x)


def test_missing_frames_inside_the_periods_are_refused():
    u = excitation()
    y = system(u)
    y[LAYOUT.starts[1] + 5] = np.nan
    with pytest.raises(AnalysisError, match="frames are missing"):
        bla(u, y, LAYOUT, fs=100.0)
