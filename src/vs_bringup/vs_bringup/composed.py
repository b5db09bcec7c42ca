"""All nodes of a graph in one process, on one EventsExecutor (`vs launch ... --composed`).

Invoked as `python -m vs_bringup.composed SPEC.json`: the launcher writes the node list and
parameters; each node's parameters are passed as node-scoped ROS arguments (-p NODE:NAME:=VALUE).
"""

from __future__ import annotations

import gc
import importlib
import json
import os
import sys
from pathlib import Path

import rclpy
import yaml

from vs_bringup.launch import namespace_args
from vs_bringup.nodes import CLASSES, NODE_NAMES
from vs_common import intra_process
from vs_common import topics as T
from vs_common.node import GIL_SWITCH_INTERVAL, init_ros, spin_until_stopped
from vs_common.parameters import StartupError, warn_unknown_parameters
from vs_common.scheduling import RT_PRIORITY_ENV, realtime_priority


def typed(value: str) -> object:
    """A command-line parameter value as rcl reads it (YAML), for a parameter file."""
    try:
        return yaml.safe_load(value) if value != "" else ""
    except yaml.YAMLError:
        return value


def container_main(argv: list[str] | None = None) -> int:
    """`container_node --ros-args -p spec:=SPEC.json [-r __ns:=NS]`: the nodes of SPEC.json
    in this process, in the spec's namespace (how `vs launch --compose` starts a container)."""
    argv = sys.argv[1:] if argv is None else argv
    spec = next((a.partition(":=")[2] for a in argv if a.startswith("spec:=")), None)
    if spec is None:
        print("container_node: error: give the node list as -p spec:=SPEC.json", file=sys.stderr)
        return 2
    try:
        return main([spec])
    except (OSError, ValueError, KeyError) as exc:
        print(f"container_node: error: cannot read {spec}: {exc}", file=sys.stderr)
        return 2


def main(argv: list[str] | None = None) -> int:
    """Run the composed graph described in the JSON file argv[0]."""
    argv = sys.argv[1:] if argv is None else argv
    spec = json.loads(open(argv[0]).read())
    namespace = spec.get("namespace", "")  # the container's -r __ns:= says the same
    ros_args = ["--ros-args", *namespace_args(namespace)]
    for f in spec.get("params_files", []):  # in order: a later file overrides an earlier
        ros_args += ["--params-file", f]
    # each node's own parameters, last (they override the files, as -p would): a parameter
    # file keyed by the node's fully qualified name (rcl's node-scoped -p NODE:NAME:=VALUE
    # cannot name a node in a namespace)
    own = {}
    for node in spec["nodes"]:
        fq = T.in_namespace(NODE_NAMES[node["exe"]], namespace)
        own[fq] = {"ros__parameters": {k: typed(v) for k, v in node["params"].items()}}
    if any(v["ros__parameters"] for v in own.values()):
        path = Path(argv[0]).with_suffix(".params.yaml")
        path.write_text(yaml.safe_dump(own, sort_keys=False))
        ros_args += ["--params-file", str(path)]
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)  # as a node's own process (vs_common.node)
    sched = realtime_priority(os.environ.get(RT_PRIORITY_ENV))
    stop = init_ros(["composed", *ros_args])
    print(f"composed: {sched}", flush=True)
    from rclpy.experimental import EventsExecutor

    bus = intra_process.enable() if spec.get("intra_process") else None
    nodes = []
    code = 0
    try:
        for node in spec["nodes"]:
            mod, _, cls = CLASSES[node["exe"]].partition(":")
            n = getattr(importlib.import_module(mod), cls)()
            warn_unknown_parameters(n)
            nodes.append(n)
        gc.collect()
        gc.freeze()
        executor = EventsExecutor()
        if bus is not None:
            bus.attach(executor)
            print(f"composed: intra-process delivery on {bus.describe()}", flush=True)
        for n in nodes:
            executor.add_node(n)
        ends = [n for n in nodes if n.get_name() in spec["ends_with"]]
        for n in nodes:
            print(f"composed: {n.get_fully_qualified_name()} started", flush=True)
        spin_until_stopped(
            executor,
            stop,
            lambda: any(getattr(n, "finished", False) for n in ends),
            lambda text: print(f"composed: {text}", flush=True),
        )
    except StartupError as exc:
        print(f"composed: error: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        stop.closing = True
        # the actuator first, while the sim and the recorder still receive its final zero
        for n in sorted(reversed(nodes), key=lambda n: n.get_name() != "actuator"):
            n.destroy_node()
        if bus is not None:
            print(
                f"composed: intra-process: {bus.delivered} messages delivered,"
                f" {bus.dropped} dropped unread for a newer one",
                flush=True,
            )
            intra_process.disable()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
