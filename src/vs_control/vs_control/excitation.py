"""A small excitation while servoing: an odd random-phase multisine (vs_control.multisine) added
to the image-space reference, so a monitor can measure the loop's camera and motor paths at
its lines while the loop runs (issue 25).

One realisation, repeated for the whole run: any window of whole periods, wherever it starts
on the period grid, is a multisine record of that many periods (the period-to-period scatter
is the noise), so a sliding window needs nothing else.

The band: from the first line f0 = 1 / period up to the loop's sensitivity bandwidth, the
lowest frequency where the design's sensitivity |S| = |A S_c / (A S_c + B R)| reaches
1 / sqrt(2). Below it the loop follows the reference (the motion carries the lines to the
encoder) and attenuates the tracker's noise; above it the loop amplifies that noise and the
motion no longer follows the excitation.

The amplitude is the peak in pixels. The default, 2 px (1.32 px rms), keeps the lines above the
rig's coarsest sensor: at K_I = 100 px/rad the 2000-count encoder reads 0.31 px a count, and
its lattice is a misfit the period-to-period scatter does not see (the motion repeats, so do
its counts). On unchanged 60 s runs at 200 frames/s (windows of 3 periods of 1 s, fits below
1.6 times what noise gives) the largest noise ratio of 57 windows was 0.33 to 0.63 at 2 px
(3 seeds, no alarm), 1.2 to 1.9 at 1.5 px (0 to 2 alarms), 1.6 at 1 px (1 alarm); the
tracker's own noise (0.04 px sd) is far below any of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vs_model.errors import ModelError
from vs_model.transfer import pmul

from .multisine import Multisine, odd_multisine
from .synthesis import Controller

DEFAULT_AMPLITUDE_PX = 2.0
DEFAULT_PERIOD_S = 1.0
BANDWIDTH_LEVEL = 1.0 / math.sqrt(2.0)  # |S| at the sensitivity bandwidth (-3 dB)


def sensitivity(controller: Controller, f_hz: np.ndarray) -> np.ndarray:
    """|S| of the loop on the controller's design plant at f_hz: A S_c / (A S_c + B R)."""
    p = controller.plant
    if p is None:
        raise ModelError("the controller has no design plant to close the loop on")
    w = 2.0 * math.pi * np.asarray(f_hz, float) * controller.dt
    z1 = np.exp(-1j * w)  # z^-1

    def at(c: np.ndarray) -> np.ndarray:
        return np.polynomial.polynomial.polyval(z1, np.asarray(c, float))

    return np.asarray(np.abs(at(pmul(p.den, controller.s)) / at(controller.characteristic())))


def sensitivity_bandwidth(controller: Controller, fs: float) -> float:
    """The lowest frequency (Hz) where |S| reaches BANDWIDTH_LEVEL (fs / 2 if never)."""
    f = np.linspace(0.0, fs / 2.0, 2001)[1:]
    above = np.nonzero(sensitivity(controller, f) >= BANDWIDTH_LEVEL)[0]
    return float(f[above[0]]) if above.size else fs / 2.0


@dataclass(frozen=True)
class ServoExcitation:
    """One multisine period (pixels) repeated from frame 0 of the run, and its plan."""

    plan: Multisine

    @property
    def period(self) -> int:
        """Frames per period."""
        return self.plan.period

    def offset(self, k: int) -> float:
        """The excitation at frame k of the run, pixels."""
        return float(self.plan.one_periods[0][k % self.plan.period])

    def series(self, n: int) -> np.ndarray:
        """The excitation's first n frames, pixels."""
        return np.resize(self.plan.one_periods[0], n)

    def rms(self) -> float:
        """The excitation's rms, pixels."""
        return float(np.sqrt(np.mean(self.plan.one_periods[0] ** 2)))

    def metadata(self) -> dict[str, object]:
        """What a bag records so the monitor need not guess (JSON-able): the plan's keys with
        `signal` = `servo_multisine`, `periods` null (repeated until the run ends) and the
        excitation's first frame."""
        meta = self.plan.metadata()
        meta.update(signal="servo_multisine", periods=None, start_frame=0, seed=self.plan.seed)
        meta["amplitude_px"] = meta.pop("amplitude")
        return meta


MIN_LINES_SPAN = 3.0  # the band reaches at least this many times its first line


def excitation_period(controller: Controller, fs: float) -> float:
    """The period (s) for a loop: DEFAULT_PERIOD_S, or the whole seconds beyond it that put
    the sensitivity bandwidth at MIN_LINES_SPAN first lines (a slow loop: longer periods)."""
    f_bw = sensitivity_bandwidth(controller, fs)
    return max(DEFAULT_PERIOD_S, float(math.ceil(MIN_LINES_SPAN / f_bw - 1e-9)))


def servo_excitation(
    controller: Controller,
    fs: float,
    amplitude_px: float = DEFAULT_AMPLITUDE_PX,
    period_s: float | None = DEFAULT_PERIOD_S,
    seed: int = 0,
    group: int = 4,
) -> ServoExcitation:
    """The excitation for a loop: odd lines of 1 / period_s Hz (None: excitation_period) from
    the first up to the controller's sensitivity bandwidth, one in each `group` left out
    (detection lines), `amplitude_px` peak, reproducible from `seed`."""
    if period_s is None:
        period_s = excitation_period(controller, fs)
    f0 = 1.0 / period_s
    f_max = min(sensitivity_bandwidth(controller, fs), fs / 2.0 - f0)
    if f_max < 3.0 * f0:
        raise ModelError(
            f"the loop's bandwidth ({f_max:.3g} Hz) leaves no band for lines of {f0:.3g} Hz:"
            " lengthen the period"
        )
    plan = odd_multisine(fs, f0, f_max, amplitude_px, 2, 1, 0, group, seed)
    return ServoExcitation(plan)
