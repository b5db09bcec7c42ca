"""Multisine identification recordings across packages: the excitation (vs_control), the
offline rig (vs_bringup), the analysis (vs_analysis)."""

from __future__ import annotations

import numpy as np
import pytest

from vs_analysis.frequency import AnalysisError
from vs_analysis.multisine import find_layout
from vs_control.identification import SteppedSine
from vs_experiments.offline import sim_model
from vs_sim.rig import RIG, rig_model


def test_a_stepped_sine_is_not_taken_for_a_multisine():
    """Its segments repeat at multiples of their periods, so some lag repeats over part of the
    record; but not over most of it, and each segment has one line."""
    plan = SteppedSine(100.0, tuple(np.round(np.linspace(0.01, 0.2, 20) * 100, 6)), (0.1,))
    with pytest.raises(AnalysisError):
        find_layout(plan.reference())


def test_the_offline_rig_and_the_sim_node_build_the_same_physics():
    from vs_model.modelfile import builtin

    offline = sim_model(100.0, ["delay:seconds=0.0013"])
    node = rig_model(builtin("paper", 100.0), ["delay:seconds=0.0013"])
    assert [repr(e) for e in offline.effects] == [repr(e) for e in node.effects]
    assert offline.interaction_gain == RIG.interaction_gain


def multisine_bag(tmp_path, fs: float, effect: str, amplitude: float = 0.1):
    """The offline rig's multisine identification (1 % to 20 % of fs), written to a bag."""
    from vs_control.multisine import odd_multisine
    from vs_experiments.offline import simulate_ident, write_bag

    plan = odd_multisine(fs, 0.01 * fs, 0.2 * fs, amplitude, periods=2, realisations=2)
    bag = tmp_path / effect.replace(":", "_").replace("=", "_")
    write_bag(simulate_ident(sim_model(fs, [effect]), plan), str(bag))
    return plan, bag


def test_the_multisine_frf_meets_the_true_model_within_its_uncertainty(tmp_path):
    """A 1.3 ms delay hidden in the rig: measured from a multisine, the camera path is the
    paper model with that delay within 3 sd at every line (the paper model alone misses by
    10 deg at 19 Hz, as the stepped sine shows), in 0.175 of the stepped sine's frames."""
    from vs_analysis.compare import measure
    from vs_analysis.predict import predict
    from vs_model.effects import parse_effect
    from vs_model.modelfile import builtin

    plan, bag = multisine_bag(tmp_path, 100.0, "delay:seconds=0.0013")
    m = measure(bag)
    assert m.excitation == "multisine" and [p.f_hz for p in m.camera] == list(plan.f_hz)
    true = builtin("paper", 100.0).with_effect(parse_effect("delay:seconds=0.0013"))
    pred = predict(true, m.fs, m.camera, m.motor, (m.encoder, m.centroid, m.command, []))
    h = np.array([p.h for p in m.camera]) / 100.0  # K_I
    sd = np.array([np.radians(p.phase_sd_deg) for p in m.camera])  # relative sd
    rel = np.abs(h / pred.camera - 1.0)
    assert np.all(rel < 3 * sd + 0.01), (rel, sd)  # 0.01: K_I calibration and the lattice
    paper = builtin("paper", 100.0).camera().bode(plan.f_hz)[1]
    lag = np.degrees(np.angle(h[-1])) - paper[-1]  # what the paper model misses at 19 Hz
    assert lag < -8.0
    assert lag == pytest.approx(np.degrees(np.angle(pred.camera[-1])) - paper[-1], abs=1.0)
    stepped = SteppedSine(100.0, tuple(np.round(np.linspace(0.01, 0.2, 20) * 100, 6)), (0.1,))
    assert plan.frames / stepped.reference().size < 0.2


@pytest.mark.parametrize(
    ("effect", "verdict"),
    [
        ("delay:seconds=0.0013", "linear"),
        ("dead_zone:width=1.0", "odd"),
        ("saturation:limit=3", "odd"),
        ("asymmetric_gain:ratio=0.7", "even"),
    ],
)
def test_the_detection_lines_name_the_rigs_nonlinearity_on_both_paths(tmp_path, effect, verdict):
    """At 200 frames/s and 0.1 rad: a delay leaves only the 2000-count encoder's residue, 41
    dB below the excited lines (under NEGLIGIBLE_DB); a dead zone of 1 and a saturation at 3
    show on the odd detection lines, an asymmetric gain on the even lines, through the
    closed encoder loop on both paths."""
    from vs_analysis.compare import measure

    _, bag = multisine_bag(tmp_path, 200.0, effect)
    nl = measure(bag).nonlinearity
    assert (nl["camera"]["verdict"], nl["motor"]["verdict"]) == (verdict, verdict), nl
    # the realisations' scatter holds the stochastic distortion, the encoder's lattice's
    # too (4.3 times the noise's with the delay alone): above the noise's on every rig here
    assert nl["camera"]["sd_total_rel"] > 2 * nl["camera"]["sd_noise_rel"] > 0


@pytest.mark.parametrize(
    ("effect", "name", "param", "value", "tol"),
    [
        ("delay:seconds=0.0013", "delay", "seconds", 0.0013, 0.0001),
        ("dead_zone:width=1.0", "dead_zone", "width", 1.0, 0.02),
        ("asymmetric_gain:ratio=0.7", "asymmetric_gain", "ratio", 0.7, 0.01),
    ],
)
def test_the_diagnosis_names_what_a_multisine_recording_hides(
    tmp_path, effect, name, param, value, tol
):
    """At 200 frames/s: the delay as from the stepped sine (1.327 ms; 1.323 from the stepped
    sine), the dead zone (1.001), and the asymmetric gain (0.700), which the stepped sine's
    encoder loop hides (its encoder 2nd harmonic stays at noise level) and the multisine's
    even lines show; each explained."""
    from vs_analysis.compare import measure
    from vs_analysis.diagnose import diagnose
    from vs_model.modelfile import builtin

    _, bag = multisine_bag(tmp_path, 200.0, effect)
    result = diagnose(measure(bag), builtin("paper", 200.0))
    best = result.candidates[0]
    assert best.effect == name and best.params[param] == pytest.approx(value, abs=tol)
    assert result.final.explained, result.final
