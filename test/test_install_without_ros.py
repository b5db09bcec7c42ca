"""The analysis without ROS, as a researcher installs it on a laptop: `pip install` of the
packages with their declared dependencies (none of them ROS) into a fresh environment, which
then has no rclpy at all, and `vs design`, `vs simulate ident`, `vs analyze compare` work."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = sorted(str(p) for p in (REPO / "src").glob("vs_*") if (p / "setup.py").is_file())


@pytest.fixture(scope="module")
def env(tmp_path_factory) -> Path:
    """A virtual environment with the nine packages pip-installed, constrained to the pins."""
    venv = tmp_path_factory.mktemp("noros") / "venv"
    base = getattr(sys, "_base_executable", sys.executable)
    subprocess.run([base, "-m", "venv", str(venv)], check=True, timeout=120)
    py = venv / "bin" / "python"
    pip = [str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    p = subprocess.run(
        [*pip, "-c", str(REPO / "requirements.txt"), *PACKAGES],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    return venv


def run(venv: Path, *argv: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(venv / "bin" / argv[0]), *argv[1:]],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
    )


def test_the_environment_has_no_ros(env):
    p = run(env, "python", "-c", "import rclpy")
    assert p.returncode != 0 and "No module named 'rclpy'" in p.stderr
    p = run(env, "python", "-m", "pip", "list", "--format=freeze")
    assert "ros-" not in p.stdout.lower()  # no ROS wheel came in as a dependency


def test_design_and_analysis_run_without_ros(env, tmp_path):
    p = run(env, "vs", "design", "deadbeat", "--model", "paper", "--json", "-")
    assert p.returncode == 0, p.stderr
    design = json.loads(p.stdout)
    assert design["S"][0] == 1.0 and "poles" in json.dumps(design).lower()
    bag = tmp_path / "ident"
    p = run(
        env,
        *("vs", "simulate", "ident", "--record", str(bag), "--frequencies", "5"),
        *("--effect", "delay:seconds=0.002"),
    )
    assert p.returncode == 0, p.stdout + p.stderr
    p = run(env, "vs", "analyze", "compare", str(bag), "--model", "paper", "--json", "-")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["camera"]["error"] > 0.05  # the hidden 2 ms delay: the paper model misses it
    p = run(
        env,
        *("vs", "analyze", "compare", str(bag), "--model", "paper"),
        *("--add", "delay:seconds=0.002", "--json", "-"),
    )
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["camera"]["error"] < 0.02  # with it, the error falls


def test_launching_a_graph_without_ros_says_what_is_missing(env):
    p = run(env, "vs", "launch", "servo", "--sim", "--duration", "1")
    assert p.returncode != 0
    assert "Traceback" not in p.stderr, p.stderr
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr  # one line
    assert "this command needs ROS 2 (rclpy is not installed)" in p.stderr


@pytest.mark.parametrize(
    "exe", ["sim_node", "tracker_node", "controller_node", "actuator_node", "recorder_node"]
)
def test_a_node_script_without_ros_says_what_is_missing_in_one_line(env, exe):
    p = run(env, exe)
    assert p.returncode == 2, p.stdout + p.stderr
    assert "Traceback" not in p.stderr and p.stderr.count("\n") == 1, p.stderr
    assert p.stderr.startswith(f"{exe}: error: this node needs ROS 2 (")
