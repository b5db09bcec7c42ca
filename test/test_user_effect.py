"""An effect of the user's own (docs/examples/structural_resonance.py), registered through
VS_EFFECT_MODULES: the simulator runs it, the diagnosis fits it, model files carry it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

BIN = Path(sys.executable).parent
EXAMPLES = Path(__file__).resolve().parents[1] / "docs" / "examples"


def vs(*argv: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(BIN / "vs"), *argv], capture_output=True, text=True, timeout=300, env=env
    )


def test_a_registered_user_effect_is_simulated_and_diagnosed(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(EXAMPLES), "VS_EFFECT_MODULES": "structural_resonance"}
    bag = tmp_path / "ident"
    spec = "structural_resonance:f_hz=30,damping=0.2"
    p = vs("simulate", "ident", "--record", str(bag), "--effect", spec, env=env)
    assert p.returncode == 0, p.stderr
    # without the module the effect is unknown: one line, exit 2
    p = vs("simulate", "ident", "--record", str(tmp_path / "x"), "--effect", spec)
    assert p.returncode == 2 and "unknown effect 'structural_resonance'" in p.stderr
    # without it no named effect fits: the diagnosis stands in for it and says so; with it,
    # it names and fits it (ahead of the stand-in, which has the same shape)
    p = vs("analyze", "diagnose", str(bag), "--json", "-")
    unnamed = json.loads(p.stdout)
    assert unnamed["candidates"][0]["effect"] == "motor_dynamics"
    assert unnamed["explanation"].startswith("no named effect accounts for the motor path")
    model = tmp_path / "improved.yaml"
    p = vs("analyze", "diagnose", str(bag), "--json", "-", "--write-model", str(model), env=env)
    assert p.returncode == 0, p.stderr
    result = json.loads(p.stdout)
    best = result["candidates"][0]
    assert best["effect"] == "structural_resonance" and result["explained"]
    assert best["stand_in"] is False and result["final"]["stand_ins"] == []
    assert best["params"]["f_hz"] == pytest.approx(30.0, rel=0.1)
    assert best["params"]["damping"] == pytest.approx(0.2, rel=0.1)
    assert best["error_after"] < result["baseline_error"]["motor"] / 5
    saved = yaml.safe_load(model.read_text())
    assert any(e["effect"] == "structural_resonance" for e in saved["effects"])
