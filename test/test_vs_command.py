"""The installed `vs` console script as a user runs it (subprocess, exit codes, files)."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

_BESIDE = Path(sys.executable).with_name("vs")
VS = str(_BESIDE) if _BESIDE.exists() else (shutil.which("vs") or "vs")


def vs(*argv: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([VS, *argv], capture_output=True, text=True, timeout=120, cwd=cwd)


def test_design_prints_the_contract():
    p = vs(
        "design",
        "deadbeat",
        "--model",
        "paper",
        "--fs",
        "100",
        "--gain",
        "1",
        "--reference",
        "ramp",
        "--json",
        "-",
    )
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["S"] == pytest.approx([1.0, -0.25, -0.75])


def test_non_causal_request_fails_cleanly():
    p = vs("design", "deadbeat", "--add", "compute_delay:seconds=-0.002")
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip().count("\n") == 0 and "compute_delay.seconds" in p.stderr


def test_demo_writes_figures_and_summary(tmp_path):
    p = vs("demo", "--out", str(tmp_path / "out"))
    assert p.returncode == 0, p.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    loops = {row["case"]: row for row in summary["loops"]}
    with_cam = loops["deadbeat with camera model (eq. 3 derived), 100 Hz"]
    assert with_cam["stable"] and all(s < 0.1 for s in with_cam["settling_s"])
    assert not loops["deadbeat without camera model (eq. 4), 100 Hz"]["stable"]
    for name in summary["files"]:
        size = (tmp_path / "out" / name).stat().st_size
        assert size > (10_000 if name.endswith((".png", ".html")) else 100), name
    # the discrepancy workflow: the hidden 1.3 ms delay named, fitted, the error falling
    d = summary["discrepancy"]
    assert d["diagnosis"]["effect"] == "delay" and d["explained"]
    assert abs(d["diagnosis"]["params"]["seconds"] - 1.3e-3) < 0.13e-3
    assert d["error_after"]["camera"] < d["error_before"]["camera"] / 5
    # the multisine part: the asymmetric gain on the even lines, named and fitted
    ms = summary["multisine"]
    assert ms["nonlinearity"]["motor"]["verdict"] == "even" and ms["frames"] == 441
    assert ms["diagnosis"]["effect"] == "asymmetric_gain"
    assert abs(ms["diagnosis"]["params"]["ratio"] - 0.7) < 0.01


def test_call_and_set_without_a_graph_say_so_in_one_line(monkeypatch):
    """`vs call` and `vs set` against a domain with no graph: one line, exit 2; a parameter
    not named NODE.NAME, or a list of mixed items, is refused before anything is sent."""
    monkeypatch.setenv("ROS_DOMAIN_ID", "98")
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    for argv, said in (
        (["call", "actuator/reset", "--timeout", "0.5"], "no service /actuator/reset within"),
        (
            ["set", "sim.effects", "['a']", "--namespace", "/left", "--timeout", "0.5"],
            "no node /left/sim within",
        ),
        (["set", "simeffects", "1"], "name the parameter as NODE.NAME"),
        (["set", "sim.effects", "[1, 'a']"], "items of one type"),
    ):
        p = vs(*argv)
        assert p.returncode == 2 and said in p.stderr, (argv, p.stderr)
        assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr
