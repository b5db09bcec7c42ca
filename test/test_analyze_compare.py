"""Record an identification with a hidden effect, compare with the paper's model, add the effect,
watch the error fall (the first step of issue 5's workflow)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent


def vs(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "vs"), *argv], capture_output=True, text=True, timeout=180)


def test_hidden_delay_error_falls_when_the_delay_is_added(ros_domain, tmp_path):
    bag = tmp_path / "ident"
    p = vs(
        "launch",
        "ident",
        "--sim",
        "--fs",
        "100",
        "--clock",
        "lockstep",
        "--record",
        str(bag),
        "--logs",
        str(tmp_path / "logs"),
        "--set",
        "ident.frequencies=5",
        "--set",
        "sim.effects=['delay:seconds=0.002','encoder_quantization:counts=2000']",
    )
    assert p.returncode == 0, p.stdout + p.stderr
    before = json.loads(
        vs("analyze", "compare", str(bag), "--model", "paper", "--json", "-").stdout
    )
    after = json.loads(
        vs(
            "analyze",
            "compare",
            str(bag),
            "--model",
            "paper",
            "--add",
            "delay:seconds=0.002",
            "--json",
            "-",
        ).stdout
    )
    found = [pt["f_hz"] for pt in before["camera"]["points"]]
    assert found == pytest.approx([1.0, 5.75, 10.5, 15.25, 20.0], rel=5e-3)  # from the data
    assert before["camera"]["error"] > 0.1
    assert after["camera"]["error"] < before["camera"]["error"] / 5
    # the error Bode says where the model fails: phase lag growing with frequency, not gain
    errs = [pt["error_phase_deg"] for pt in before["camera"]["points"]]
    assert errs[-1] < -10 and all(b < a for a, b in zip(errs, errs[1:]))
    assert before["motor"]["error"] < 0.02 and before["frame_drops"] == 0
    assert abs(before["camera"]["interaction_gain"] - 100.0) < 1.0  # K_I calibrated at 1 Hz


def test_bad_bags(ros_domain, tmp_path):
    p = vs("analyze", "compare", str(tmp_path / "none"))
    assert p.returncode == 2 and "no bag at" in p.stderr
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "metadata.yaml").write_text("not: [a bag")
    p = vs("analyze", "compare", str(tmp_path / "broken"))
    assert p.returncode == 2 and "cannot open bag" in p.stderr and "Traceback" not in p.stderr
