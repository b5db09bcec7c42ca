"""Recordings as a rig makes them (issue 13): started or stopped in the middle of a sine, the
excitation's amplitude changing from one frequency to the next, the encoder faster than the
camera. Each is measured as the whole, regular recording would be."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest

from vs_analysis.compare import compare, measure
from vs_control.identification import SteppedSine
from vs_experiments.offline import IdentRun, sim_model, simulate_ident, write_bag
from vs_model.modelfile import builtin

FS = 100.0
FREQS = (3.0, 8.0, 15.0)


def plan(amplitude: float = 0.1, freqs=FREQS) -> SteppedSine:
    return SteppedSine(FS, freqs, (amplitude,), 2.0, 20.0, min_measure_s=2.0)


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    run = simulate_ident(sim_model(FS), plan(), seed=3)
    bag = tmp_path_factory.mktemp("whole") / "bag"
    write_bag(run, bag)
    return run, measure(bag)


def cut(run: IdentRun, a: int, b: int) -> IdentRun:
    return replace(
        run,
        **{
            f: getattr(run, f)[a:b]
            for f in ("stamp", "reference", "encoder", "command", "centroid")
        },
    )


def gains(points) -> dict[float, tuple[float, float]]:
    return {round(p.f_hz, 1): (p.gain_db, p.phase_deg) for p in points}


def test_a_recording_started_and_stopped_in_the_middle_of_a_sine(whole, tmp_path):
    """Cut 2.5 periods into the first frequency's sine and 2.5 periods before the last one
    ends: the same three frequencies are found, each from its whole periods, and every gain
    and phase agrees with the whole recording's (0.05 dB, 0.5 deg: the periods left out)."""
    run, m = whole
    first, last = m.segments[0], m.segments[-1]
    period0 = FS / first.f_hz
    period1 = FS / last.f_hz
    a = int(first.crossings[0] + 2.5 * period0)
    b = int(last.crossings[-1] - 2.5 * period1)
    bag = tmp_path / "cut"
    write_bag(cut(run, a, b), bag)
    mc = measure(bag)
    for path in ("camera", "motor"):
        full, part = gains(getattr(m, path)), gains(getattr(mc, path))
        assert set(part) == set(full) == {3.0, 8.0, 15.0}
        for f, (g, ph) in full.items():
            assert part[f][0] == pytest.approx(g, abs=0.05), (path, f)
            assert part[f][1] == pytest.approx(ph, abs=0.5), (path, f)


@dataclass
class Concatenated:
    """A stepped sine whose amplitude changes from one frequency to the next."""

    fs: float
    parts: tuple[SteppedSine, ...]

    def reference(self) -> np.ndarray:
        return np.concatenate([p.reference() for p in self.parts])


def test_the_amplitude_changing_between_frequencies_changes_no_gain(tmp_path):
    """0.1, 0.05 and 0.2 rad at 3, 8 and 15 Hz against 0.1 rad throughout, on a rig with an
    ideal encoder: the measured input amplitudes follow the plan, the gains and phases do not
    (a linear rig: 0.02 dB, 0.2 deg, the scatter of segment starts and pixel sampling), and
    the paper model, the rig's own, leaves only noise on both. With the sim's 2000-count
    encoder the same change moves the camera gain at 8 Hz by more than 0.04 dB (0.08 dB
    measured): the encoder's lattice is an amplitude-dependent effect, a fact of the data
    the diagnosis has to reckon with."""
    amps = (0.1, 0.05, 0.2)
    mixed = Concatenated(FS, tuple(plan(a, (f,)) for a, f in zip(amps, FREQS)))
    ideal = replace(builtin("paper", FS), interaction_gain=100.0)
    m, mm, mq, mqq = (
        run_and_measure(rig, p, tmp_path / name)
        for rig, p, name in (
            (ideal, plan(), "even"),
            (ideal, mixed, "mixed"),
            (sim_model(FS), plan(), "even_quantised"),
            (sim_model(FS), mixed, "mixed_quantised"),
        )
    )
    inputs = {round(p.f_hz, 1): p.input_amplitude for p in mm.motor}
    for (f, a), base in zip(zip(FREQS, amps), m.motor):
        assert inputs[f] / base.input_amplitude == pytest.approx(a / 0.1, rel=0.15)
    for path in ("camera", "motor"):
        full, part = gains(getattr(m, path)), gains(getattr(mm, path))
        for f, (g, ph) in full.items():
            assert part[f][0] == pytest.approx(g, abs=0.02), (path, f)
            assert part[f][1] == pytest.approx(ph, abs=0.2), (path, f)
    paper = builtin("paper", FS)
    e0, e1 = compare(m, paper)["camera"]["error"], compare(mm, paper)["camera"]["error"]
    assert e0 < 0.005 and e1 < 0.005  # the rig's own model: noise (0.0015 and 0.0008 seen)
    lattice = abs(gains(mq.camera)[8.0][0] - gains(mqq.camera)[8.0][0])
    assert lattice > 0.04


def run_and_measure(rig, p, bag):  # noqa: ANN001, ANN201
    write_bag(simulate_ident(rig, p, seed=3), bag)
    return measure(bag)


@pytest.mark.parametrize("per_frame", [2, 5])
def test_an_encoder_faster_than_the_camera_is_read_at_the_frame_instants(
    whole, tmp_path, per_frame
):
    """The encoder at 2 and 5 times the frame rate: read at each frame's instant, the
    measurement is exactly the one-reading-per-frame recording's, and a warning says so."""
    run, m = whole
    bag = tmp_path / "fast"
    write_bag(run, bag, encoder_per_frame=per_frame)
    mf = measure(bag)
    assert any(
        f"runs at {per_frame * FS:.6g} Hz, the camera at 100 frames/s" in w for w in mf.warnings
    ), mf.warnings
    assert mf.fs == m.fs and mf.drops == m.drops
    for path in ("camera", "motor"):
        assert gains(getattr(mf, path)) == gains(getattr(m, path))
