"""The diagnosis on simulated identifications with an effect the `paper` model lacks.

Each run: the offline rig (same SimRig, tracker and encoder loop as `vs launch ident --sim
--clock lockstep`) with a hidden effect, written to a bag, measured and diagnosed against the
nominal `paper` model. The diagnosis must name the effect (or a set that contains it, when the
data cannot tell them apart), fit its parameter within 10 %, and the error on that path must
fall at least 5 times when it is added.

The sim's encoder reads 2000 counts per revolution, which the paper model lacks too. With the
verdict calibrated on the recording's own noise (vs_analysis.noise) that lattice is seen (chi2
1.6 to 1.9 times what noise gives with every other effect right), so the diagnosis finds
`encoder_quantization` at exactly 2000 counts beside the hidden effects; the "true model" the
errors are held against includes it.
"""

from __future__ import annotations

import numpy as np
import pytest

from vs_analysis.compare import compare, measure
from vs_analysis.diagnose import DiagnosisResult, diagnose
from vs_control.identification import SteppedSine
from vs_experiments.offline import sim_model, simulate_ident, write_bag
from vs_model.discretize import ContinuousMotion
from vs_model.effects import Effect, Param, parse_effect
from vs_model.modelfile import builtin


def run_bag(tmp_path, fs: float, effects: list, amplitudes=(0.1,), seed: int = 1):
    plan = SteppedSine.default(fs, amplitudes=amplitudes)
    rig = sim_model(fs)
    for e in effects:
        rig = rig.with_effect(parse_effect(e) if isinstance(e, str) else e)
    bag = tmp_path / "ident"
    write_bag(simulate_ident(rig, plan, seed=seed), bag)
    return measure(bag)


CASES = [
    # (id, fs, hidden effect, amplitudes, parameter, true value)
    ("delay", 100.0, "delay:seconds=0.0013", (0.1,), "seconds", 0.0013),
    ("exposure", 100.0, "exposure:fraction=0.5", (0.1,), "fraction", 0.5),
    ("motor_lag", 100.0, "motor_lag:tau=0.003", (0.1,), "tau", 0.003),
    ("dead_zone", 200.0, "dead_zone:width=0.3", (0.05, 0.2), "width", 0.3),
    ("encoder_quantization", 100.0, "encoder_quantization:counts=200", (0.1,), "counts", 200),
]


@pytest.mark.parametrize("name,fs,hidden,amps,param,true", CASES, ids=[c[0] for c in CASES])
def test_diagnosis_names_the_hidden_effect(tmp_path, name, fs, hidden, amps, param, true):
    m = run_bag(tmp_path, fs, [hidden], amps)
    result = diagnose(m, builtin("paper", fs))
    improved = result.improved
    best = result.candidates[0]
    named = {best.effect, *result.indistinguishable}
    assert name in named, result.explanation
    found = next(c for c in result.candidates if c.effect == name)
    assert found.params[param] == pytest.approx(true, rel=0.10)
    path = found.path
    before = result.baseline_error[path]
    assert found.error_after < before / 5
    # the hidden effect and, unless it is the lattice itself, the sim's own encoder
    assert found_besides_the_lattice(result, improved) == {name}
    assert result.final.explained and result.final.noise_ratio < 1.5
    # the improved model, compared as a user would, shows the same fall
    assert compare(m, improved)[path]["error"] < before / 5


def test_the_lattice_found_after_the_best_effect_explains_is_said_too(tmp_path):
    """The demo's short plan (12 frequencies): the delay alone already leaves only noise, then
    the re-check adds the 2000-count lattice; the explanation, not only `final`, says so (the
    demo's report used to describe the delay alone beside an error of the final model's)."""
    plan = SteppedSine(100.0, tuple(np.round(np.linspace(0.01, 0.2, 12) * 100.0, 6)), (0.1,))
    bag = tmp_path / "ident"
    write_bag(
        simulate_ident(
            sim_model(100.0).with_effect(parse_effect("delay:seconds=0.0013")), plan, seed=1
        ),
        bag,
    )
    result = diagnose(measure(bag), builtin("paper", 100.0))
    improved = result.improved
    assert result.explained and result.final.effects == ("delay", "encoder_quantization")
    assert improved.effect("encoder_quantization")["counts"] == 2000
    assert (
        "The final model also has encoder_quantization: the encoder reads whole counts"
        in (result.explanation)
    )


def test_delay_and_rolling_shutter_are_reported_together_with_the_experiment(tmp_path):
    m = run_bag(tmp_path, 100.0, ["delay:seconds=0.0013"])
    result = diagnose(m, builtin("paper", 100.0))
    assert result.candidates[0].effect == "delay"
    assert result.indistinguishable == ("rolling_shutter",)
    assert "delay is indistinguishable on this data from rolling_shutter" in result.explanation
    assert "another image row" in result.explanation
    assert "phase lag growing linearly with frequency" in result.explanation


SIM_ENCODER = "encoder_quantization:counts=2000"  # the sim's encoder (vs_sim.rig)


def true_error(m, fs: float, effects: list) -> dict[str, float]:
    """Each path's error under the paper model with exactly the hidden effects and the sim's
    own 2000-count encoder."""
    rig = builtin("paper", fs)
    for e in [*effects, SIM_ENCODER]:
        rig = rig.with_effect(parse_effect(e) if isinstance(e, str) else e)
    res = compare(m, rig)
    return {p: res[p]["error"] for p in ("camera", "motor")}


def found_besides_the_lattice(result: DiagnosisResult, improved) -> set[str]:  # noqa: ANN001
    """The effects found, less the sim's own 2000-count encoder, which the paper model lacks
    and the diagnosis rightly finds beside the hidden ones (another count is kept)."""
    found = set(result.final.effects)
    if (
        "encoder_quantization" in found
        and improved.effect("encoder_quantization")["counts"] == 2000
    ):
        found.discard("encoder_quantization")
    return found


def test_a_combination_of_two_is_found_one_at_a_time(tmp_path):
    """One effect per path (delay on the camera's, a motor lag): both found with their
    parameters (refitted together), and each path's error within 1.5 times the error of the
    paper model with exactly these two effects (1.0 times seen)."""
    hidden = ["delay:seconds=0.0015", "motor_lag:tau=0.002"]
    m = run_bag(tmp_path, 100.0, hidden)
    result = diagnose(m, builtin("paper", 100.0))
    improved = result.improved
    assert not result.explained  # no single effect explains both paths
    assert found_besides_the_lattice(result, improved) == {"delay", "motor_lag"}
    assert result.final.explained
    assert improved.effect("delay")["seconds"] == pytest.approx(0.0015, rel=0.1)
    assert improved.effect("motor_lag")["tau"] == pytest.approx(0.002, rel=0.1)
    best = true_error(m, 100.0, hidden)
    for path in ("camera", "motor"):
        assert result.final.error[path] < result.baseline_error[path] / 5
        assert result.final.error[path] <= 1.5 * best[path], path


class StructuralResonance(Effect):
    """Not in the catalogue: the arm's velocity answers through a lightly damped mode."""

    name = "test_structural_resonance"
    path = "motor"
    params = (Param("f_hz", "Hz", 30.0), Param("damping", "", 0.2))

    def shape_motion(self, motion: ContinuousMotion) -> ContinuousMotion:
        w, z = 2 * np.pi * self["f_hz"], self["damping"]
        a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, -w * w, -2 * z * w]])
        return ContinuousMotion(a, np.array([[0.0], [0.0], [w * w]]), np.array([1.0, 0.0, 0.0]))


def test_an_effect_outside_the_catalogue_beside_one_inside_it(tmp_path):
    """Issue 13's case: a resonance the catalogue lacks (motor path) and a 1.3 ms delay
    (camera path). No named effect fits the motor path, so the diagnosis stands in for it
    with `motor_dynamics` (second-order: the mode's f and damping come out, and it is said
    to be no named effect); beside it the delay is found within 10 % (1.298 ms seen) and
    both paths' errors fall to within 1.5 times the true model's (0.8 times seen). Without a
    stand-in the delay came out 16 % short: the exposure integrates the motion the motor
    model predicts within each frame, so the camera path inherits a motor-path misfit."""
    hidden = [StructuralResonance(), "delay:seconds=0.0013"]
    m = run_bag(tmp_path, 100.0, hidden)
    result = diagnose(m, builtin("paper", 100.0))
    improved = result.improved
    assert found_besides_the_lattice(result, improved) == {"motor_dynamics", "delay"}
    assert improved.effect("delay")["seconds"] == pytest.approx(0.0013, rel=0.1)
    mode = improved.effect("motor_dynamics")
    assert mode["f_hz"] == pytest.approx(30.0, rel=0.1)
    assert mode["damping"] == pytest.approx(0.2, rel=0.1)
    assert result.candidates[0].effect == "motor_dynamics"
    assert result.candidates[0].stand_in is True
    assert result.final.stand_ins == ("motor_dynamics",)
    assert result.final.explained
    best = true_error(m, 100.0, hidden)
    for path in ("camera", "motor"):
        assert result.final.error[path] < result.baseline_error[path] / 5
        assert result.final.error[path] <= 1.5 * best[path], path
    assert "no named effect" in result.explanation
    assert "a mode at 29.9 Hz" in result.explanation or "a mode at 30" in result.explanation
    (caveat,) = result.final.caveats
    assert "conditional on the stand-in" in caveat


class DriverFilter(Effect):
    """Not in the catalogue and not second-order: the driver smooths the drive through a
    third-order Butterworth low-pass, w^3 / ((s + w)(s^2 + w s + w^2))."""

    name = "test_driver_filter"
    path = "motor"
    params = (Param("f_hz", "Hz", 25.0),)

    def shape_motion(self, motion: ContinuousMotion) -> ContinuousMotion:
        w = 2 * np.pi * self["f_hz"]
        a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-(w**3), -2 * w * w, -2 * w]])
        return motion.driven_through(a, np.array([0.0, 0.0, w**3]), np.array([1.0, 0.0, 0.0]))


def test_a_stand_in_of_lower_order_than_the_effect_is_approximate_and_said_to_be(tmp_path):
    """A third-order driver filter (25 Hz) beside a 1.3 ms delay: the second-order stand-in
    with a compute delay approximates the filter (compute delay 4.0 ms, 24.3 Hz, damping
    0.65: 1.42 times what noise gives), the delay is found within 5 % (1.316 ms seen) and the
    camera error falls 17 times, to within 2 times the true model's (1.6 times seen: the
    stand-in's motion within the frame is close, not exact)."""
    hidden = [DriverFilter(), "delay:seconds=0.0013"]
    m = run_bag(tmp_path, 100.0, hidden)
    result = diagnose(m, builtin("paper", 100.0))
    improved = result.improved
    assert {"delay", "motor_dynamics"} <= set(result.final.effects)
    assert improved.effect("delay")["seconds"] == pytest.approx(0.0013, rel=0.05)
    assert result.final.noise_ratio < 3.0
    best = true_error(m, 100.0, hidden)
    camera = result.final.error["camera"]
    assert camera < result.baseline_error["camera"] / 10
    assert camera <= 2.0 * best["camera"]
    assert result.final.error["motor"] < result.baseline_error["motor"] / 20


class PincushionDistortion(Effect):
    """Not in the catalogue, and no linear stand-in can mimic it: the lens magnifies more
    away from the centre, image = K_I p (1 + (p / angle)^2), a third harmonic in the centroid
    of the sign the catalogue's `projection` (radius sin p) cannot give."""

    name = "test_pincushion_distortion"
    path = "camera"
    linear = False
    params = (Param("angle", "rad", 0.25),)

    def map_image(self, position: np.ndarray, interaction_gain: float) -> np.ndarray:
        p = np.asarray(position, dtype=float)
        return interaction_gain * p * (1.0 + (p / self["angle"]) ** 2)


def test_an_effect_outside_the_catalogue_is_not_explained(tmp_path):
    m = run_bag(tmp_path, 100.0, [PincushionDistortion()])
    result = diagnose(m, builtin("paper", 100.0))
    assert result.explained is False and result.final.explained is False
    assert result.explanation.startswith("not explained")
    assert "harmonics in the output" in result.final.residual  # the symptom is described


def test_a_resonance_alone_is_stood_in_for_and_not_named(tmp_path):
    """A resonance alone: the stand-in fits it (f and damping within 10 %) and the verdict
    says that the physics is still to be named."""
    m = run_bag(tmp_path, 100.0, [StructuralResonance()])
    result = diagnose(m, builtin("paper", 100.0))
    improved = result.improved
    assert result.candidates[0].effect == "motor_dynamics"
    assert improved.effect("motor_dynamics")["f_hz"] == pytest.approx(30.0, rel=0.1)
    assert result.explanation.startswith("no named effect")
    assert result.indistinguishable == ()  # a stand-in has no physical twins


def test_the_true_model_leaves_only_noise(tmp_path):
    """The paper model with the sim's encoder is the sim's model: nothing is missing, and its
    chi2 is below what the bootstrap of the recording's noise gives (the residual holds the
    lattice's sawtooth and the tracker's pixel-locked error, deterministic, which the bootstrap
    resamples as noise: 0.37 times seen). The sds
    are about 3 times too generous (noise alone gives chi2/dof 0.08 to 0.3, not 1), which is
    what the calibration is for."""
    m = run_bag(tmp_path, 100.0, [])
    result = diagnose(m, builtin("paper", 100.0).with_effect(parse_effect(SIM_ENCODER)))
    assert result.explained and result.candidates == () and result.steps == ()
    assert result.baseline_noise_ratio < 1.0
    assert 0.05 < result.noise.scale["camera"] < 0.5
    assert "times what this recording's noise gives" in result.explanation


def test_the_sims_encoder_lattice_alone_is_found_at_its_counts(tmp_path):
    """Against the paper model the same recording misses only the 2000-count encoder: found
    at exactly 2000 (read from the readings' lattice), after which the data are noise."""
    m = run_bag(tmp_path, 100.0, [])
    result = diagnose(m, builtin("paper", 100.0))
    improved = result.improved
    assert result.baseline_noise_ratio > 1.5  # a lattice is seen above the noise (1.57)
    assert result.final.effects == ("encoder_quantization",)
    assert improved.effect("encoder_quantization")["counts"] == 2000
    assert result.explained and result.final.noise_ratio < 1.0


def test_two_effects_on_the_camera_path_are_found_together(tmp_path):
    """Issue 13's case: a shorter exposure (half the frame) and a 0.8 ms transport delay at
    500 frames/s. A delay alone fits the phase but leaves the exposure's gain shape: 3.7
    times what noise gives (the issue's 5.5 is the error ratio), so it is not called
    explained; refitted jointly, delay and exposure are both found (each within 10 %; only
    d + a T/2 = 1.3 ms is well determined, and the report says so with its sd) and the camera
    error falls to that of the true model."""
    hidden = ["exposure:fraction=0.5", "delay:seconds=0.0008"]
    m = run_bag(tmp_path, 500.0, hidden)
    result = diagnose(m, builtin("paper", 500.0))
    improved = result.improved
    best = result.candidates[0]
    assert best.effect == "delay" and not result.explained
    assert best.noise_ratio > 3.0  # a delay alone leaves 3.7 times what noise gives
    assert found_besides_the_lattice(result, improved) == {"delay", "exposure"}
    assert result.final.explained
    assert improved.effect("delay")["seconds"] == pytest.approx(0.0008, rel=0.1)
    assert improved.effect("exposure")["fraction"] == pytest.approx(0.5, rel=0.1)
    (trade,) = result.final.trade_offs
    assert set(trade.parameters) == {"delay.seconds", "exposure.fraction"}
    assert trade.value == pytest.approx(0.0013, rel=0.01)  # d + a T/2, T = 2 ms
    assert 0 < trade.sd < 0.01 * trade.value
    assert "Nyquist" in trade.separate
    assert result.final.caveats is None  # the motor path is explained
    best_error = true_error(m, 500.0, hidden)
    assert result.final.error["camera"] < result.baseline_error["camera"] / 5
    assert result.final.error["camera"] <= 1.5 * best_error["camera"]


def test_saturation_is_judged_from_the_amplitude_dependence(tmp_path):
    m = run_bag(tmp_path, 100.0, ["saturation:limit=1.5"], amplitudes=(0.1, 0.4))
    result = diagnose(m, builtin("paper", 100.0))
    best = result.candidates[0]
    assert best.effect == "saturation" and result.explained
    assert best.params.limit == pytest.approx(1.5, rel=0.1)
    assert best.error_after < result.baseline_error["motor"] / 5
    assert "changes by" in result.explanation  # the amplitude dependence is the evidence


def test_projection_is_judged_from_the_amplitude_dependence(tmp_path):
    """No free parameter (the radius is the calibrated K_I): the gain falls as 2 J1(A)/A."""
    m = run_bag(tmp_path, 100.0, ["projection:radius=100"], amplitudes=(0.1, 0.6))
    result = diagnose(m, builtin("paper", 100.0))
    assert result.candidates[0].effect == "projection" and result.explained
    before = result.baseline_error["camera"]
    assert result.candidates[0].error_after < before / 3  # small to begin with: 0.018
