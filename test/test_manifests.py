"""Each package.xml declares what its package imports (and nothing it does not), so the
manifests cannot drift from the code again: a missing <exec_depend> breaks a rosdep install."""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from vs_common.entry import ROS_MODULES

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGES = sorted(p.name for p in SRC.glob("vs_*") if (p / "package.xml").is_file())
# Python module -> the manifest's key: rosdep's name, as ros/rosdistro's rosdep/python.yaml
# spells it (checked against its copy of 2026-08-22)
KEYS = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "cv2": "python3-opencv",
    "matplotlib": "python3-matplotlib",
    "rosbags": "python3-rosbags-pip",  # rosdep's key (a pip package; no Debian package)
    "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis",
    # pip's mcap has no rosdep key of its own; mcap-ros2-support (a pip key) requires it
    "mcap": "mcap-ros2-support",
    "ruamel": "python3-ruamel.yaml",  # rosbags' YAML library
}


def imports(files: list[Path]) -> set[str]:
    """The top-level modules `files` import, stdlib and relative imports left out."""
    out: set[str] = set()
    for f in files:
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.Import):
                out.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                out.add(node.module.split(".")[0])
    return {m for m in out if m not in sys.stdlib_module_names}


def dynamic_imports(files: list[Path]) -> set[str]:
    """Packages named in strings such as 'vs_camera.camera_node:CameraNode' (importlib)."""
    out: set[str] = set()
    for f in files:
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                head = node.value.split(".")[0]
                if head.startswith("vs_") and "." in node.value and " " not in node.value:
                    out.add(head)
    return out


def declared(pkg: str, tags: tuple[str, ...]) -> set[str]:
    root = ET.parse(SRC / pkg / "package.xml").getroot()
    return {e.text.strip() for t in tags for e in root.iter(t) if e.text}


def code(pkg: str, tests: bool) -> list[Path]:
    # the package's own sources: not the egg-info or a build/ copy (stale in a used tree)
    files = [
        f
        for f in (SRC / pkg).rglob("*.py")
        if ".egg-info" not in str(f) and "build" not in f.relative_to(SRC / pkg).parts
    ]
    is_test = lambda f: "test" in f.relative_to(SRC / pkg).parts[:-1]  # noqa: E731
    return [f for f in files if is_test(f) == tests and f.name != "setup.py"]


@pytest.mark.parametrize("pkg", PACKAGES)
def test_the_manifest_declares_what_the_package_imports(pkg):
    files = code(pkg, tests=False)
    needed = {KEYS.get(m, m) for m in imports(files)} - {pkg}
    have = declared(pkg, ("exec_depend", "depend"))
    assert not needed - have, f"{pkg}/package.xml lacks <exec_depend> for {sorted(needed - have)}"
    # its nodes spin on rclpy (through vs_common.node); composed nodes are imported by name
    used = needed | dynamic_imports(files) | {"rclpy"}
    assert not have - used, f"{pkg}/package.xml declares unused {sorted(have - used)}"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_the_manifest_declares_what_the_tests_import(pkg):
    needed = {KEYS.get(m, m) for m in imports(code(pkg, tests=True))} - {pkg}
    have = declared(pkg, ("exec_depend", "depend", "test_depend"))
    assert not needed - have, f"{pkg}/package.xml lacks <test_depend> for {sorted(needed - have)}"


def test_the_imports_are_found():
    """The check itself: it sees the imports it must (a parser that found none would pass)."""
    assert {"rclpy", "sensor_msgs", "vs_common"} <= imports(code("vs_actuator", tests=False))


# every key the manifests use that is not a ROS package: those rosdep knows (rosdep/python.yaml
# of ros/rosdistro, 2026-08-22); the ROS packages are in Jazzy's distribution
ROSDEP_SYSTEM_KEYS = {
    "python3-numpy",
    "python3-scipy",
    "python3-yaml",
    "python3-opencv",
    "python3-matplotlib",
    "python3-pytest",
    "python3-hypothesis",
    "python3-rosbags-pip",
    "mcap-ros2-support",
    "python3-ruamel.yaml",
}
ROS_PACKAGES = ROS_MODULES  # the ROS 2 packages a ROS-free install lacks (vs_common.entry)


@pytest.mark.parametrize("pkg", PACKAGES)
def test_every_key_is_one_rosdep_resolves(pkg):
    keys = declared(pkg, ("exec_depend", "depend", "test_depend", "build_depend"))
    unknown = keys - ROSDEP_SYSTEM_KEYS - ROS_PACKAGES - set(PACKAGES)
    assert not unknown, f"{pkg}/package.xml: keys rosdep does not know: {sorted(unknown)}"
