"""`colcon build` of src/ gives the layout `ros2 run <package> <node>` uses, and every node
starts from the install tree (ros2cli has no PyPI wheel, so the test does what `ros2 run`
does: find the package in the ament index, run lib/<package>/<executable>)."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
NODES = {
    "vs_sim": "sim_node",
    "vs_tracker": "tracker_node",
    "vs_camera": "camera_node",
    "vs_control": "controller_node",
    "vs_actuator": "actuator_node",
    "vs_recorder": "recorder_node",
    "vs_monitor": "monitor_node",
}


@pytest.fixture(scope="module")
def install(tmp_path_factory) -> Path:
    ws = tmp_path_factory.mktemp("ws")
    shutil.copytree(
        REPO / "src", ws / "src", ignore=shutil.ignore_patterns("*.egg-info", "__pycache__", "test")
    )
    p = subprocess.run(
        [str(BIN / "colcon"), "build", "--base-paths", "src"],
        cwd=ws,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    return ws / "install"


def install_env(install: Path) -> dict[str, str]:
    """The environment `source install/setup.sh` gives."""
    out = subprocess.run(
        ["bash", "-c", f". {install}/setup.sh && env -0"],
        capture_output=True,
        timeout=60,
        check=True,
    ).stdout
    return dict(item.split("=", 1) for item in out.decode().split("\0") if "=" in item)


def ros2_run(env: dict[str, str], package: str, executable: str) -> Path:
    """Resolve like `ros2 run`: the package's prefix from the ament index, then lib/<package>."""
    for prefix in env["AMENT_PREFIX_PATH"].split(os.pathsep):
        if (Path(prefix) / "share/ament_index/resource_index/packages" / package).exists():
            exe = Path(prefix) / "lib" / package / executable
            assert exe.exists() and os.access(exe, os.X_OK)
            return exe
    raise AssertionError(f"package {package} not in the ament index")


def test_every_package_is_indexed_with_its_package_xml(install):
    for pkg in ("vs_model", "vs_common", "vs_analysis", *NODES):
        assert (install / pkg / "share" / pkg / "package.xml").exists()
        assert (install / pkg / "share/ament_index/resource_index/packages" / pkg).exists()


def test_the_parameter_and_launch_files_are_installed_where_vs_launch_finds_them(install):
    share = install / "vs_bringup" / "share" / "vs_bringup"
    assert (share / "config" / "servo.yaml").is_file()
    assert {p.name for p in (share / "launch").glob("*.launch.xml")} == {
        "servo.launch.xml",
        "servo_sim.launch.xml",
    }
    env = install_env(install)
    found = subprocess.run(
        [
            sys.executable,
            "-c",
            "from vs_bringup.launch import config_file as c; print(c('servo.yaml'))",
        ],
        env={**env, "PYTHONPATH": env.get("PYTHONPATH", "")},
        capture_output=True,
        text=True,
        timeout=60,
        cwd=install,
    )
    assert found.stdout.strip() == str(share / "config" / "servo.yaml"), found.stderr


def test_every_node_starts_from_the_install_tree(install, peer, tmp_path):
    env = {
        **install_env(install),
        "ROS_DOMAIN_ID": os.environ["ROS_DOMAIN_ID"],
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    }
    where = subprocess.run(
        [sys.executable, "-c", "import vs_sim; print(vs_sim.__file__)"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    ).stdout
    assert str(install) in where  # the install tree, not the source checkout
    args = {
        "recorder_node": ["-p", f"bag:={tmp_path / 'bag'}"],
        "camera_node": ["-p", f"source:={tmp_path}"],
    }
    procs = {}
    for pkg, exe in NODES.items():
        cmd = [str(ros2_run(env, pkg, exe)), "--ros-args", *args.get(exe, [])]
        procs[exe] = subprocess.Popen(
            cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
    # stop them once they are all up (start-up takes seconds on a loaded machine)
    expected = {"sim", "tracker", "controller", "actuator", "recorder"}
    up = peer.spin_until(lambda: expected <= set(peer.node.get_node_names()), 60.0)
    peer.spin_until(lambda: False, 1.0)
    outputs = {}
    for exe, p in procs.items():
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
        try:
            outputs[exe] = (p.wait(timeout=10), p.stdout.read())
        except subprocess.TimeoutExpired:
            p.kill()
            outputs[exe] = (None, p.stdout.read())
    assert up, f"not all nodes came up: {outputs}"
    for exe, (code, text) in outputs.items():
        if exe == "camera_node":  # an empty folder: the defined one-line refusal
            assert code == 2 and "no images" in text, text
        else:
            assert code == 0 and "Traceback" not in text, (exe, text)
    assert "simulating paper" in outputs["sim_node"][1]
    # a lifecycle node waits for its manager (vs launch sets autostart:=true)
    assert "waiting for a lifecycle manager" in outputs["actuator_node"][1]
