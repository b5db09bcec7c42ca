"""The launch files and parameter files a full ROS install uses (they cannot be run here: no
launch wheel): each names installed executables and parameters its nodes declare, and
`vs launch` reads the same parameter file."""

from __future__ import annotations

import ast
import importlib
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

from vs_bringup.launch import build_graph, config_file
from vs_bringup.nodes import CLASSES, NODE_NAMES
from vs_common.parameters import ParameterSchema
from vs_common.scheduling import LOOP_RT_PRIORITY, RT_PRIORITY_ENV

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGES = sorted(p.name for p in SRC.glob("vs_*") if (p / "setup.py").is_file())
LAUNCH = sorted((SRC / "vs_bringup" / "launch").glob("*.launch.xml"))
CONFIG = SRC / "vs_bringup" / "config" / "servo.yaml"


def executables(pkg: str) -> dict[str, Path]:
    """console script -> the module file that defines its node, from the package's setup.py
    and the script function in the package's __init__ (run_main("MODULE:main", ...))."""
    text = (SRC / pkg / "setup.py").read_text()
    init = (SRC / pkg / pkg / "__init__.py").read_text()
    out = {}
    for exe, module, attr in re.findall(r'"(\w+) = ([\w.]+):(\w+)"', text):
        if module == pkg:
            found = re.search(rf'run_main\("([\w.]+):\w+", "{attr}"\)', init)
            assert found, f"{pkg}/__init__.py has no script {attr}"
            module = found.group(1)
        out[exe] = SRC / pkg / (module.replace(".", "/") + ".py")
    return out


def schemas(module: Path) -> list[ParameterSchema]:
    """The parameter tables (vs_common.parameters.ParameterSchema) a node module defines."""
    name = ".".join(module.relative_to(module.parents[1]).with_suffix("").parts)
    mod = importlib.import_module(name)
    return [v for v in vars(mod).values() if isinstance(v, ParameterSchema)]


def declared(module: Path) -> set[str]:
    """Parameter names a node module declares: its ParameterSchema tables, declare(self,
    NAME, ...), its local shorthands d(NAME, ...) / p(NAME, ...), and declare_qos(self, KEY,
    ...) as qos.KEY."""
    names: set[str] = {"use_sim_time"}  # every rclpy node's
    names |= {p.name for schema in schemas(module) for p in schema.params}
    for node in ast.walk(ast.parse(module.read_text())):
        if not isinstance(node, ast.Call) or not isinstance(node.func, ast.Name):
            continue
        args = [a.value for a in node.args if isinstance(a, ast.Constant)]
        strs = [a for a in args if isinstance(a, str)]
        if node.func.id == "declare" and strs:
            names.add(strs[0])
        elif node.func.id in ("d", "p") and node.args and isinstance(node.args[0], ast.Constant):
            names.add(str(node.args[0].value))
        elif node.func.id == "declare_qos" and strs:
            names.add(f"qos.{strs[0]}")
    return names


# node name -> (package, executable), as vs launch starts them (its own tables)
NODE_EXE = {NODE_NAMES[exe]: (cls.split(".")[0], exe) for exe, cls in CLASSES.items()}


def test_the_declared_parameter_finder_sees_the_parameters():
    """The finder itself (a finder that found nothing would let every file pass)."""
    found = declared(executables("vs_actuator")["actuator_node"])
    assert {"driver", "command_limit", "position_min", "autostart", "qos.command"} <= found
    assert "bogus" not in found


@pytest.mark.parametrize("launch_file", LAUNCH, ids=lambda p: p.name)
def test_each_launch_file_names_installed_executables_and_declared_parameters(launch_file):
    root = ET.parse(launch_file).getroot()
    nodes = list(root.iter("node"))
    assert nodes, launch_file
    for n in nodes:
        pkg, exe, name = n.get("pkg"), n.get("exec"), n.get("name")
        assert (SRC / pkg / "package.xml").is_file(), f"{launch_file.name}: no package {pkg}"
        exes = executables(pkg)
        assert exe in exes, f"{launch_file.name}: {pkg} installs no {exe} (has {sorted(exes)})"
        have = declared(exes[exe])
        for param in n.iter("param"):
            if param.get("from"):
                src = param.get("from")
                assert src.endswith("/config/servo.yaml") or "$(var params)" == src, src
                continue
            assert param.get("name") in have, f"{name}: no parameter {param.get('name')}"
    # the launch file's own default for `params` is the installed parameter file
    default = next(a.get("default") for a in root.iter("arg") if a.get("name") == "params")
    assert default == "$(find-pkg-share vs_bringup)/config/servo.yaml"


def test_the_parameter_file_names_only_declared_parameters():
    data = yaml.safe_load(CONFIG.read_text())
    for key, section in data.items():
        name = key.rsplit("/", 1)[-1]
        assert key == f"/**/{name}", f"{key}: match the node in any namespace (/**/{name})"
        pkg, exe = NODE_EXE[name]
        have = declared(executables(pkg)[exe])
        unknown = set(section["ros__parameters"]) - have
        assert not unknown, f"{name} declares no {sorted(unknown)}"


def test_vs_launch_reads_the_installed_parameter_file_first():
    assert config_file("servo.yaml") == CONFIG
    user = str(CONFIG)  # any existing file stands in for the user's
    for n in build_graph("servo", True, "lockstep", 100.0, 1.0, None, [], [user]):
        assert n.params_files[0] == str(CONFIG), n.name  # then the user's files, then -p
        assert n.params_files[1:] == [user]


def test_the_parameter_files_and_launch_files_are_installed():
    text = (SRC / "vs_bringup" / "setup.py").read_text()
    assert '("share/" + PACKAGE + "/config", glob("config/*.yaml"))' in text
    assert '("share/" + PACKAGE + "/launch", glob("launch/*.launch.xml"))' in text


def runtime_declared(module: Path) -> tuple[set[str], set[str]]:
    """(parameters declared with read_only=False, the node's RUNTIME_PARAMETERS) of a module."""
    tree = ast.parse(module.read_text())
    consts = {  # module-level tuples of names (CONFIGURE_PARAMETERS, ...)
        t.id: node.value
        for node in tree.body
        if isinstance(node, ast.Assign)
        for t in node.targets
        if isinstance(t, ast.Name)
    }

    def names(value: ast.AST) -> set[str]:
        if isinstance(value, ast.Tuple):
            constants = [e.value for e in value.elts if isinstance(e, ast.Constant)]
            return {c for c in constants if isinstance(c, str)}
        if isinstance(value, ast.Name):
            return names(consts[value.id])
        if isinstance(value, ast.BinOp):
            return names(value.left) | names(value.right)
        return set()

    writable = {n for schema in schemas(module) for n in schema.runtime}
    runtime: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            kw = {k.arg: k.value for k in node.keywords}
            flag = kw.get("read_only")
            star = [k.value for k in node.keywords if k.arg is None]  # **runtime
            off = (isinstance(flag, ast.Constant) and flag.value is False) or star
            first = node.args[1] if node.func.id == "declare" else next(iter(node.args), None)
            if off and isinstance(first, ast.Constant) and isinstance(first.value, str):
                writable.add(first.value)
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "RUNTIME_PARAMETERS" for t in node.targets
        ):
            if isinstance(node.value, ast.Attribute):  # PARAMETERS.runtime
                runtime |= {n for schema in schemas(module) for n in schema.runtime}
            else:
                runtime |= names(node.value)
    return writable, runtime


@pytest.mark.parametrize("name", sorted(NODE_EXE))
def test_a_parameter_is_read_only_unless_its_node_applies_it_at_runtime(name):
    """Every writable parameter is one the node's set-parameters callback handles
    (RUNTIME_PARAMETERS); the rest are read-only, so a set is refused, never ignored."""
    pkg, exe = NODE_EXE[name]
    writable, runtime = runtime_declared(executables(pkg)[exe])
    assert writable == runtime, (name, writable, runtime)


def test_the_runtime_parameter_finder_sees_them():
    writable, runtime = runtime_declared(executables("vs_actuator")["actuator_node"])
    assert {"driver", "command_limit", "position_max"} <= writable
    assert writable == runtime
    writable, _ = runtime_declared(executables("vs_tracker")["tracker_node"])
    assert writable == {
        "threshold",
        "weighting",
        "roi_half_size",
        "min_pixels",
        "peak_fraction",
        "noise_sigmas",
    }


def test_the_analysis_reads_the_topics_of_the_table():
    """vs_analysis runs without ROS (no vs_common import), so it keeps its own copy of the
    names; it must be the table's."""
    from vs_analysis.compare import TOPICS as ANALYSIS
    from vs_analysis.monitor_bag import REFERENCE_TOPIC
    from vs_common import topics as T
    from vs_experiments.offline import TOPICS as OFFLINE

    assert ANALYSIS == {
        "encoder": T.ENCODER.absolute,
        "centroid": T.CENTROID.absolute,
        "command": T.COMMAND.absolute,
        "reference": T.IDENT_REFERENCE.absolute,
        "plan": T.IDENT_PLAN.absolute,
    }
    assert REFERENCE_TOPIC == T.REFERENCE_ACTIVE.absolute  # the monitor's reference
    # the offline rig records no plan: its multisine bags are read as a user's own are
    assert {k: v[0] for k, v in OFFLINE.items()} == {
        k: v for k, v in ANALYSIS.items() if k != "plan"
    }


@pytest.mark.parametrize("launch_file", LAUNCH, ids=lambda p: p.name)
def test_each_launch_file_runs_the_loop_at_real_time_priority_and_the_recorder_below(launch_file):
    """As `vs launch` does on the live clock: VS_RT_PRIORITY from the rt_priority argument
    (default vs launch's) for every node, for the recorder the one vs launch gives it below
    that (vs_bringup.launch.recorder_rt_priority, as a launch-file expression)."""
    from vs_bringup.launch import RECORDER_RT_PRIORITY, recorder_rt_priority

    root = ET.parse(launch_file).getroot()
    default = next(a.get("default") for a in root.iter("arg") if a.get("name") == "rt_priority")
    assert default == str(LOOP_RT_PRIORITY)
    for n in root.iter("node"):
        env = {e.get("name"): e.get("value") for e in n.iter("env")}
        if n.get("name") == "recorder":
            value = env.pop(RT_PRIORITY_ENV)
            m = re.fullmatch(r"\$\(eval '(\d+) if \$\(var rt_priority\) > (\d+) else 0'\)", value)
            assert m and int(m[1]) == int(m[2]) == RECORDER_RT_PRIORITY, value
            for loop in range(100):  # the expression is the launcher's rule
                assert (int(m[1]) if loop > int(m[2]) else 0) == recorder_rt_priority(loop)
            assert env == {}
        else:
            assert env == {RT_PRIORITY_ENV: "$(var rt_priority)"}, n.get("name")


def test_the_parameter_page_is_what_the_nodes_declare():
    """docs/parameters.md is generated from the nodes' tables: regenerate it with
    `python -m vs_bringup.parameter_docs docs/parameters.md` when a parameter changes."""
    from vs_bringup.parameter_docs import page

    assert (SRC.parent / "docs" / "parameters.md").read_text() == page()


@pytest.mark.parametrize("exe", sorted(CLASSES))
def test_each_node_prints_its_parameters_on_help_without_starting(exe):
    """`NODE --help` used to start the node; now its usage and table, exit 0, no DDS."""
    import subprocess
    import sys

    p = subprocess.run(
        [str(Path(sys.executable).parent / exe), "--help"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith(f"usage: {exe} [--ros-args")
    module, _, cls = CLASSES[exe].partition(":")
    schema = getattr(importlib.import_module(module), cls).PARAMETERS
    shown = [ln.split()[0] for ln in p.stdout.splitlines() if ln.startswith("  ")]
    assert shown == [q.name for q in schema.params]


def test_the_node_table_and_the_packages_scripts_agree():
    """vs_bringup.nodes is the one table; each setup.py installs exactly its scripts (and
    vs_bringup the container that runs them in one process)."""
    installed = {exe for pkg in PACKAGES for exe in executables(pkg)} - {"vs", "container_node"}
    assert installed == set(CLASSES)
    for exe, target in CLASSES.items():
        pkg = target.split(".")[0]
        assert exe in executables(pkg), (exe, pkg)
