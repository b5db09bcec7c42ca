"""Each effect composed in one place (vs_model.loop.LoopModel): a user's static image map, on
its own or after `projection`, changes the simulator's images and the analysis' prediction the
same way, so the model with it fits a recording made with it."""

from __future__ import annotations

import numpy as np
import pytest

from vs_analysis.compare import compare, measure
from vs_control.identification import SteppedSine
from vs_experiments.offline import sim_model, simulate_ident, write_bag
from vs_model.effects import Effect, Param, parse_effect
from vs_model.loop import LoopModel
from vs_model.modelfile import builtin
from vs_sim.rig import SimRig


class Lens(Effect):
    """Not in the catalogue: a lens magnifying away from the centre, image = K_I p (1 + (p /
    angle)^2), p the position the image shows (after `projection`: its sine)."""

    name = "test_lens"
    path = "camera"
    linear = False
    params = (Param("angle", "rad", 1.5),)

    def map_image(self, position: np.ndarray, interaction_gain: float) -> np.ndarray:
        p = np.asarray(position, dtype=float)
        return interaction_gain * p * (1.0 + (p / self["angle"]) ** 2)


K_I = 100.0  # the rig's pixels per rad (vs_sim.rig.RIG)
P = np.array([-0.3, -0.1, 0.0, 0.05, 0.2])


def expected(p: np.ndarray, projection: bool) -> np.ndarray:
    seen = np.sin(p) if projection else p  # projection: radius K_I, so the image shows sin p
    return K_I * seen * (1.0 + (seen / 1.5) ** 2)


@pytest.mark.parametrize("projection", [False, True], ids=["alone", "after_projection"])
def test_the_simulator_and_the_model_map_the_image_alike(projection):
    effects = ["projection:radius=100"] if projection else []
    model = sim_model(100.0, effects).with_effect(Lens())
    rig = SimRig(model)
    x, _ = rig.to_pixels(P)
    assert x - rig.centre[0] == pytest.approx(expected(P, projection), rel=1e-12)
    assert model.image_position(P)[0] == pytest.approx(expected(P, projection), rel=1e-12)


def _bag(tmp_path, model: LoopModel):
    plan = SteppedSine(100.0, tuple(np.round(np.linspace(0.01, 0.2, 8) * 100.0, 6)), (0.5,))
    write_bag(simulate_ident(model, plan, seed=1), tmp_path / "ident")
    return measure(tmp_path / "ident")


def test_a_user_image_map_is_predicted_as_it_is_simulated(tmp_path):
    """A recording made with the lens after `projection` (0.5 rad sines): the model with both
    fits the camera path (0.0034 seen) as neither map alone does (the lens alone, what the
    last map winning gave before maps were composed: 0.016; the projection alone: 0.036)."""
    truth = sim_model(100.0, ["projection:radius=100"]).with_effect(Lens())
    m = _bag(tmp_path, truth)
    paper = builtin("paper", 100.0).with_effect(parse_effect("encoder_quantization:2000"))
    error = {
        label: compare(m, model)["camera"]["error"]
        for label, model in {
            "both": paper.with_effect(parse_effect("projection:radius=100")).with_effect(Lens()),
            "projection": paper.with_effect(parse_effect("projection:radius=100")),
            "lens": paper.with_effect(Lens()),
        }.items()
    }
    assert error["both"] < 0.005, error
    assert error["both"] < error["projection"] / 3, error
    assert error["both"] < error["lens"] / 3, error
