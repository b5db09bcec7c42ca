"""Model files: round trip, built-ins, and bad files."""

import pytest

from vs_model.effects import make_effect
from vs_model.errors import ModelError
from vs_model.modelfile import builtin, load, save


def test_round_trip(tmp_path):
    m = builtin("paper", 200.0).with_effect(make_effect("delay", seconds=0.0013))
    save(m, tmp_path / "m.yaml")
    back = load(str(tmp_path / "m.yaml"))
    assert back.effects == m.effects and back.frame_rate == 200.0
    assert load(str(tmp_path / "m.yaml"), 500.0).frame_rate == 500.0


@pytest.mark.parametrize(
    "text, message",
    [
        ("effects: [{effect: warp}]", "unknown effect 'warp'"),
        ("effects: [{effect: exposure, fraction: 2}]", "fraction must be <= 1"),
        ("frame_rate: -5", "frame_rate must be a positive number"),
        ("colour: red", "unknown key 'colour'"),
        ("effects: {effect: delay}", "must be a list"),
        ("effects: [{effect: delay}, {effect: delay}]", "listed twice"),
        ("[1, 2", "cannot read model file"),
        ("- 1", "must be a mapping"),
    ],
)
def test_bad_model_files(tmp_path, text, message):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ModelError, match=message):
        load(str(p))


def test_missing_model():
    with pytest.raises(ModelError, match="neither a built-in"):
        load("/nonexistent/model.yaml")
