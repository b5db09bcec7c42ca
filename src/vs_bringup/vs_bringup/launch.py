"""`vs launch`: start a graph of node processes, stop it cleanly, report who died.

Graphs:
- servo: sim (or your camera and motor), tracker, controller, actuator; image steps by default;
- sense: sim (or camera) and tracker only.
With --sim the motor is simulated (vs_sim); without it, the camera node reads `camera.source`
and the actuator uses `actuator.driver` (serial or null). DDS stays on this host unless
ROS_AUTOMATIC_DISCOVERY_RANGE is set otherwise. Ctrl-C or --duration stops every node
(SIGTERM, then SIGKILL after 5 s); the exit status is 1 if a node died on its own with an error.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from vs_common import topics as T
from vs_common.loop_timing import default_actuation_delay
from vs_common.scheduling import LOOP_RT_PRIORITY, RT_PRIORITY_ENV
from vs_model.errors import ModelError
from vs_model.testbed import TESTBED

from .nodes import CLASSES, NAMES
from .processes import Processes, node_environment, ros_environment
from .shm import remove_stale

GRAPHS = ("servo", "sense", "ident", "calibrate")


@dataclass
class NodeSpec:
    """An executable, its node name, its parameters and ROS parameter files."""

    name: str
    exe: str
    params: dict[str, str] = field(default_factory=dict)
    params_files: list[str] = field(default_factory=list)
    env: dict[str, str] = field(default_factory=dict)  # added to the process's environment
    spec: str | None = None  # a container's node list (vs_bringup.composed)
    members: list[str] = field(default_factory=list)  # a container's nodes
    namespace: str = ""  # '' or '/left': the node's namespace (its names are relative)

    def args(self) -> list[str]:
        out = namespace_args(self.namespace)
        if self.spec is not None:  # a container: its nodes' parameters are in the spec
            return out + ["-p", f"spec:={self.spec}"]
        for f in self.params_files:
            out += ["--params-file", f]
        for k, v in self.params.items():
            out += ["-p", f"{k}:={v}"]
        return out


def namespace_args(namespace: str) -> list[str]:
    """ROS arguments that put a node in `namespace`, with the simulated clock of a lockstep
    graph (/clock, absolute in rclpy) moved along: two instruments, two clocks."""
    if not namespace:
        return []
    return ["-r", f"__ns:={namespace}", "-r", f"/clock:={namespace}/clock"]


COMMON_PREFIXES = ("qos",)  # dotted parameters every node declares (qos.<topic>)


def parse_sets(sets: list[str]) -> tuple[dict[str, str], dict[str, dict[str, str]]]:
    """--set NAME=VALUE (every node) and --set NODE.NAME=VALUE (one node)."""
    common: dict[str, str] = {}
    per: dict[str, dict[str, str]] = {}
    for item in sets:
        key, eq, value = item.partition("=")
        if not eq or not key:
            raise ModelError(f"--set expects NAME=VALUE or NODE.NAME=VALUE, got '{item}'")
        node, dot, name = key.partition(".")
        if dot and node in NAMES:
            per.setdefault(node, {})[name] = value
        elif dot and node not in COMMON_PREFIXES:
            raise ModelError(
                f"--set {item}: no node '{node}' (nodes: {', '.join(NAMES)}; a parameter "
                f"of every node: NAME=VALUE or {'/'.join(COMMON_PREFIXES)}.NAME=VALUE)"
            )
        else:
            common[key] = value
    return common, per


def build_graph(
    graph: str,
    sim: bool,
    clock: str,
    fs: float,
    duration: float,
    record: str | None,
    sets: list[str],
    params_files: list[str] | None = None,
    actuation_delay: float | None = None,
    namespace: str = "",
    rt_priority: int = LOOP_RT_PRIORITY,
    monitor: bool = False,
    excite: float | None = None,
) -> list[NodeSpec]:
    """The node specs of a graph, in start order (the frame source last).

    servo: `monitor` adds the model-health monitor (below the loop, as the recorder) and
    turns the controller's excitation on at `excite` px peak (default with the monitor:
    vs_control.excitation.DEFAULT_AMPLITUDE_PX; `excite` alone excites without a monitor).

    `actuation_delay` (s) goes to the actuator and the controller alike (one value: the plant
    the controller is designed for is the one the actuator makes). Default: 0 in lockstep (the
    computation takes no time, as the paper's rig), otherwise the nodes' own default
    (vs_common.loop_timing.default_actuation_delay).
    On the live clock every node but the recorder runs at real-time priority `rt_priority`
    (SCHED_FIFO, where permitted; 0: normal scheduling) and the recorder below it (_recorder);
    lockstep leaves scheduling as inherited (time waits for the computation).
    """
    if graph not in GRAPHS:
        raise ModelError(f"unknown graph '{graph}' (available: {', '.join(GRAPHS)})")
    if clock not in ("realtime", "lockstep"):
        raise ModelError(f"--clock must be realtime or lockstep, got '{clock}'")
    if clock == "lockstep" and not sim:
        raise ModelError("--clock lockstep needs --sim (real hardware runs in real time)")
    parse_sets(sets)  # a bad --set is refused before anything else is checked
    lock = clock == "lockstep"
    time_params = {"use_sim_time": "true"} if lock else {}
    if actuation_delay is None:
        actuation_delay = 0.0 if lock else default_actuation_delay(fs)
    if not 0.0 <= actuation_delay <= 1.0:
        raise ModelError(f"--actuation-delay must be in [0, 1] s, got {actuation_delay:g}")
    timing = {"actuation_delay": repr(float(actuation_delay))}
    nodes = _loop_nodes(graph, sim, lock, fs, timing, time_params)
    monitor_priority = 0 if lock else recorder_rt_priority(rt_priority)
    nodes += _monitoring(graph, sim, fs, time_params, monitor, excite, nodes, monitor_priority)
    if record:
        nodes.insert(0, _recorder(graph, record, lock, sim, rt_priority))
    nodes.append(_frame_source(graph, sim, clock, fs, duration, record))
    return _configured(nodes, graph, sets, params_files, rt_priority, namespace, lock)


def _loop_nodes(
    graph: str,
    sim: bool,
    lock: bool,
    fs: float,
    timing: dict[str, str],
    time_params: dict[str, str],
) -> list[NodeSpec]:
    """The tracker, the controller or the experiment, and the actuator of a graph."""
    # live, the tracker takes the newest image; in lockstep nothing goes stale (time stands
    # still) and an encoder loop (ident, calibrate) can run ahead of it: it queues every image
    tracker_qos = {"qos.image": "reliable"} if lock else {}
    nodes = [NodeSpec("tracker", "tracker_node", {**time_params, **tracker_qos})]
    driver = "sim" if sim else "null"
    if graph == "servo":
        nodes.append(
            NodeSpec(
                "controller",
                "controller_node",
                {"frame_rate": str(fs), **timing, **time_params},
            )
        )
    if graph in ("ident", "calibrate"):
        # started through its service, as a stack starts it (vs_bringup.experiment)
        nodes.append(
            NodeSpec(
                graph,
                f"{graph}_node",
                {"frame_rate": str(fs), "wait_for_start": "true", **time_params},
            )
        )
    if graph != "sense":
        # publication stays synchronous (the lowest latency) on rigs too: on the UDP-loopback
        # transport (vs_common.transport) no publish waits out Fast DDS's shared-memory checks
        nodes.append(
            NodeSpec(
                "actuator",
                "actuator_node",
                # configured and active at start: vs launch is its own lifecycle manager
                {
                    "frame_rate": str(fs),
                    "driver": driver,
                    "autostart": "true",
                    **timing,
                    **time_params,
                },
            )
        )
    return nodes


def _monitoring(
    graph: str,
    sim: bool,
    fs: float,
    time_params: dict[str, str],
    monitor: bool,
    excite: float | None,
    nodes: list[NodeSpec],
    rt_priority: int,
) -> list[NodeSpec]:
    """The controller's excitation set in `nodes`, and the monitor node when asked for: its
    subscriptions at `rt_priority` (the recorder's, below the loop), its judging process at
    normal scheduling (vs_monitor.worker)."""
    if not monitor and excite is None:
        return []
    if graph != "servo":
        raise ModelError("--monitor and --excite belong to the servo graph")
    from vs_control.excitation import DEFAULT_AMPLITUDE_PX

    amplitude = DEFAULT_AMPLITUDE_PX if excite is None else excite
    if not 0.0 < amplitude <= 1000.0:
        raise ModelError(f"--excite must be in (0, 1000] px, got {amplitude:g}")
    controller = next(n for n in nodes if n.name == "controller")
    controller.params["excite"] = repr(float(amplitude))
    if not monitor:
        return []
    params = {"frame_rate": str(fs), **time_params}
    if sim:  # the simulated rig's encoder, as its identification finds it
        params["effects"] = f"['encoder_quantization:counts={TESTBED.encoder_counts}']"
    spec = NodeSpec("monitor", "monitor_node", params)
    spec.env[RT_PRIORITY_ENV] = str(rt_priority)
    return [spec]


RECORDER_RT_PRIORITY = 1  # live, under a real-time loop: below it, above the host's other work


def _recorder(graph: str, record: str, lock: bool, sim: bool, rt_priority: int) -> NodeSpec:
    """The recorder of a graph: the loop's topics, readiness for the sim, below the loop.

    Live under a real-time loop (its priority above RECORDER_RT_PRIORITY): SCHED_FIFO at
    RECORDER_RT_PRIORITY where permitted, below every loop node and ahead of the host's other
    work (a nice value means nothing to a real-time thread); otherwise, and where real time is
    not permitted, normal scheduling, niced (its `niceness`). Niced 10 beside a real-time loop
    the recorder bought the loop nothing and starved behind the host's other work (measured:
    python -m bench.recorder --graph, 1000 frames/s on a loaded 2-core host: every frame kept
    in 4 of 4 runs at FIFO 1, in 1 of 4 niced 10 and 1 of 4 at nice 0)."""
    if Path(record).exists():
        raise ModelError(f"bag {record} already exists: choose a new name")
    loop = {
        "servo": [
            T.CENTROID.name,
            T.COMMAND.name,
            T.REFERENCE_ACTIVE.name,
            T.ENCODER.name,
            T.APPLIED.name,
        ],
        "ident": [
            T.CENTROID.name,
            T.COMMAND.name,
            T.ENCODER.name,
            T.IDENT_REFERENCE.name,
        ],
        "calibrate": [T.CENTROID.name, T.COMMAND.name, T.ENCODER.name],
        "sense": [T.CENTROID.name],
    }[graph]
    params = {"bag": record}
    if not lock:  # live: the ground truth would cost the loop (recorded in lockstep)
        from vs_recorder.recorder_node import DEFAULT_TOPICS, TRUTH_TOPICS

        kept = [t for t in DEFAULT_TOPICS if t not in TRUTH_TOPICS]
        params["topics"] = "[" + ",".join(f"'{t}'" for t in kept) + "]"
    if sim:  # the sim waits until the recorder hears every loop topic (live runs too:
        # under load discovery is slow, and a step published before would be missed)
        params["ready_when_matched"] = "[" + ",".join(f"'{t}'" for t in loop) + "]"
    rec = NodeSpec("recorder", "recorder_node", params)
    if not lock:  # below the loop: it takes what the loop leaves
        rec.env[RT_PRIORITY_ENV] = str(recorder_rt_priority(rt_priority))
    return rec


def recorder_rt_priority(loop: int) -> int:
    """The live recorder's VS_RT_PRIORITY under a loop at real-time priority `loop`:
    RECORDER_RT_PRIORITY when that is below the loop's, else 0 (normal scheduling)."""
    return RECORDER_RT_PRIORITY if loop > RECORDER_RT_PRIORITY else 0


def _frame_source(
    graph: str, sim: bool, clock: str, fs: float, duration: float, record: str | None
) -> NodeSpec:
    """The sim (waiting for the graph before frame 0) or the camera."""
    lock = clock == "lockstep"
    if sim:
        src = NodeSpec("sim", "sim_node", {"frame_rate": str(fs), "clock": clock})
        if lock:  # a frame that times out breaks determinism: wait long for each command
            src.params["lockstep_timeout"] = "5.0"
        # frame 0 once the whole chain is connected (in lockstep: deterministic runs)
        extra = 1 if record else 0
        wait = [f"{T.CENTROID.name}:{(0 if graph == 'sense' else 1) + extra}"]
        if graph != "sense":
            wait.append(f"{T.COMMAND.name}:{1 + extra}")
            # the experiment's encoder loop listens (the actuator only with position limits)
            readers = (0 if graph == "servo" else 1) + extra
            if readers:
                wait.append(f"{T.ENCODER.name}:{readers}")
        if record:
            wait.append(f"{T.RECORDER_READY.name}:1")
        src.params["wait_for"] = "[" + ",".join(f"'{w}'" for w in wait) + "]"
        if duration > 0:
            src.params["duration"] = str(duration)
    else:
        src = NodeSpec("camera", "camera_node", {"frame_rate": str(fs)})
        if duration > 0:
            src.params["duration"] = str(duration)
    return src


def _configured(
    nodes: list[NodeSpec],
    graph: str,
    sets: list[str],
    params_files: list[str] | None,
    rt_priority: int,
    namespace: str,
    lock: bool,
) -> list[NodeSpec]:
    """The nodes with the parameter files, --set values, priority and namespace."""
    common, per = parse_sets(sets)
    for f in params_files or []:
        if not Path(f).is_file():
            raise ModelError(f"parameter file {f} not found")
    # the installed parameter file first (the one launch/servo.launch.xml reads), then the
    # user's files, then --set and the launcher's own values (-p wins over files)
    params_files = [str(config_file("servo.yaml")), *(params_files or [])]
    absent = sorted(set(per) - {n.name for n in nodes})
    if absent:
        raise ModelError(
            f"--set names node '{absent[0]}', which graph {graph} does not run "
            f"(it runs: {', '.join(n.name for n in nodes)})"
        )
    if not 0 <= rt_priority <= 99:
        raise ModelError(f"--rt-priority must be in 0 to 99, got {rt_priority}")
    namespace = check_namespace(namespace)
    for n in nodes:
        if not lock:
            n.env.setdefault(RT_PRIORITY_ENV, str(rt_priority))
        else:
            n.params.update(lockstep_qos(n.exe))
        n.namespace = namespace
        n.params.update({k: v for k, v in common.items()})
        n.params.update(per.get(n.name, {}))
        n.params_files = list(params_files or [])
    return nodes


def lockstep_qos(exe: str) -> dict[str, str]:
    """In lockstep every best-effort topic of the node is reliable: time waits for the
    computation, so latency costs nothing, and a datagram a loaded host drops (a best-effort
    reader's socket full) would be a frame missing from the recording (the recorder then
    subscribes reliable too: vs_recorder.recorder_node.compatible_qos)."""
    import importlib

    if exe not in CLASSES:
        return {}
    module, _, cls = CLASSES[exe].partition(":")
    schema = getattr(importlib.import_module(module), cls).PARAMETERS
    return {
        p.name: "reliable"
        for p in schema.params
        if p.name.startswith("qos.") and p.default in ("best_effort", "sensor_data")
    }


def config_file(name: str) -> Path:
    """An installed parameter file of vs_bringup: share/vs_bringup/config/NAME in a colcon or
    pip install, or the source tree's config/ (an editable install)."""
    here = Path(__file__).resolve()
    candidates = [
        here.parents[1] / "config" / name,  # the source tree (editable install)
        Path(sys.prefix) / "share" / "vs_bringup" / "config" / name,  # pip install
        *(p / "share" / "vs_bringup" / "config" / name for p in here.parents),  # colcon
    ]
    for c in candidates:
        if c.is_file():
            return c
    raise ModelError(f"vs_bringup's parameter file {name} is not installed (looked in {here})")


def check_namespace(namespace: str) -> str:
    """'' (the root) or an absolute ROS namespace such as '/left' (ModelError otherwise)."""
    ns = namespace.rstrip("/") if namespace not in ("", "/") else ""
    if ns and not re.fullmatch(r"(/[A-Za-z][A-Za-z0-9_]*)+", ns):
        raise ModelError(
            "--namespace must look like /left or /robot/left (letters, digits, _),"
            f" got '{namespace}'"
        )
    return ns


def _terminate(signum: int, frame: object) -> None:
    """SIGTERM to the launcher stops the graph like Ctrl-C."""
    raise KeyboardInterrupt


CONTAINER = "container"  # the name of the process that runs the composed nodes
FRAME_SOURCES = ("sim", "camera")


LOOP = "loop"  # --compose loop: the loop's nodes, as a frame grabber's process runs them
LOOP_NODES = (*FRAME_SOURCES, "tracker", "controller", "actuator", "ident", "calibrate")


def composed_names(nodes: list[NodeSpec], option: str | None) -> list[str]:
    """The node names `--compose OPTION` puts in one process (`loop`: those of LOOP_NODES
    the graph runs)."""
    names = [x for x in (option or "").split(",") if x]
    if names == [LOOP]:
        return [n.name for n in nodes if n.name in LOOP_NODES]
    return names


def compose(nodes: list[NodeSpec], names: list[str], log_dir: Path) -> list[NodeSpec]:
    """`nodes` with those named in `names` run in one process (vs_bringup.composed, one
    EventsExecutor), started where the last of them was (the frame source stays last).

    The container writes `container.json` (its nodes and parameters) to `log_dir`; it ends
    when one of its nodes finishes (the frame source or the experiment, if it runs one).
    """
    import json

    known = {n.name for n in nodes}
    unknown = [x for x in names if x not in known]
    if unknown:
        raise ModelError(
            f"--compose names node '{unknown[0]}', which this graph does not run "
            f"(it runs: {', '.join(n.name for n in nodes)})"
        )
    inside = [n for n in nodes if n.name in names]
    if len(inside) < 2:
        return nodes
    last = max(i for i, n in enumerate(nodes) if n.name in names)
    ends: list[str] = [x for x in ("ident", "calibrate") if x in names]
    if not ends and last == len(nodes) - 1:
        ends = [nodes[-1].name]
    log_dir.mkdir(parents=True, exist_ok=True)
    path = log_dir / f"{CONTAINER}.json"
    path.write_text(json.dumps(container_spec(inside, ends), indent=2))
    env = {k: v for n in inside for k, v in n.env.items()}
    priorities = [int(n.env[RT_PRIORITY_ENV]) for n in inside if RT_PRIORITY_ENV in n.env]
    if priorities:  # one process, one policy: its most urgent member's
        env[RT_PRIORITY_ENV] = str(max(priorities))
    container = NodeSpec(
        CONTAINER,
        "container_node",
        env=env,
        spec=str(path),
        members=[n.name for n in inside],
        namespace=inside[0].namespace,
    )
    out = [n for i, n in enumerate(nodes) if n.name not in names or i == last]
    return [container if n.name in names else n for n in out]


def container_spec(nodes: list[NodeSpec], ends: list[str]) -> dict[str, object]:
    """What vs_bringup.composed runs: the nodes with their parameters, the parameter files
    in order (each once), the nodes whose end ends the run, the namespace, and whether its
    nodes deliver to one another within the process (when the frame source is one of them:
    vs_common.intra_process; then every node that counts a topic's readers is inside)."""
    return {
        "nodes": [{"exe": n.exe, "params": n.params} for n in nodes],
        "params_files": list(dict.fromkeys(f for n in nodes for f in n.params_files)),
        "ends_with": ends,
        "namespace": nodes[0].namespace if nodes else "",
        "intra_process": any(n.name in FRAME_SOURCES for n in nodes),
    }


def launch_composed(nodes: list[NodeSpec], duration: float, log_dir: Path | None = None) -> int:
    """All nodes in one process (vs_bringup.composed); ends like `launch`."""
    import json
    import sys

    log_dir = log_dir or Path(tempfile.mkdtemp(prefix="vs-launch-"))
    log_dir.mkdir(parents=True, exist_ok=True)
    ends = [n.name for n in nodes if n.name in ("ident", "calibrate")] or [nodes[-1].name]
    (log_dir / "composed.json").write_text(json.dumps(container_spec(nodes, ends), indent=2))
    with open(log_dir / "composed.log", "w") as log:
        p = subprocess.Popen(
            [sys.executable, "-m", "vs_bringup.composed", str(log_dir / "composed.json")],
            stdout=log,
            stderr=subprocess.STDOUT,
            # one process: every node's extra environment applies to all of them
            env=node_environment(
                ros_environment(), {k: v for n in nodes for k, v in n.env.items()}
            ),
            start_new_session=True,  # Ctrl-C reaches the launcher, which stops the process
        )
        try:
            p.wait(timeout=duration + 30.0 if duration > 0 else None)
        except (KeyboardInterrupt, subprocess.TimeoutExpired):
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    if p.returncode < 0:  # killed: its DDS shared-memory files stay behind
        remove_stale()
    print(f"vs launch: composed process exited {p.returncode}; log {log_dir / 'composed.log'}")
    return 0 if p.returncode == 0 else 1


def _members(nodes: list[NodeSpec]) -> set[str]:
    return {m for n in nodes for m in n.members}


GRACE = 30.0  # wall s beyond --duration before a run counts as stalled
LOG_LINE = re.compile(r"^\[(\w+)\] \[[\d.]+\] \[[\w./]+\]: (.*)$")


def node_errors(log_dir: Path, names: list[str], most: int = 3) -> list[str]:
    """'NODE: text' for the first `most` distinct ERROR lines of each node's log."""
    out = []
    for name in names:
        log = log_dir / f"{name}.log"
        seen: list[str] = []
        for line in log.read_text().splitlines() if log.is_file() else ():
            m = LOG_LINE.match(line)
            if m and m.group(1) in ("ERROR", "FATAL") and m.group(2) not in seen:
                seen.append(m.group(2))
        out += [f"{name}: {text}" for text in seen[:most]]
    return out


# the sim's closing line (vs_sim.run.Run.end_line): its count of the frames it published
SIM_END = re.compile(r"run complete at frame \d+ \([^)]*\): (\d+) frames published")


def frames_published(log_dir: Path) -> int | None:
    """The frames the sim says it published, from its closing line in the run's logs (its own
    log or a container's); None without one (a camera, a sim that did not finish)."""
    for log in sorted(log_dir.glob("*.log")):
        m = SIM_END.search(log.read_text(errors="replace"))
        if m:
            return int(m.group(1))
    return None


def closing_lines(log_dir: Path, names: list[str]) -> list[str]:
    """'NODE: text' for each node's last log line (its closing summary)."""
    out = []
    for name in names:
        log = log_dir / f"{name}.log"
        lines = log.read_text().strip().splitlines() if log.is_file() else []
        if lines:
            m = LOG_LINE.match(lines[-1])
            out.append(f"{name}: {m.group(2) if m else lines[-1]}")
    return out


def death_line(name: str, code: int, last: str) -> str:
    """The launcher's one line for a node that ended on its own with `code` (negative: the
    signal that killed it), with its log's last line."""
    if code < 0:
        try:
            how = f"was killed by {signal.Signals(-code).name} (exit status {code})"
        except ValueError:
            how = f"was killed by signal {-code} (exit status {code})"
    else:
        how = f"exited with status {code}"
    m = LOG_LINE.match(last)
    return f"vs launch: {name} {how}; its last line: {m.group(2) if m else last}"


def keep_stops(nodes: list[NodeSpec], log_dir: Path) -> None:
    """The actuator keeps a latched stop in the run's log folder (unless told where): killed
    and started again within the run, it starts stopped (vs_actuator.stop_file); a new run
    starts clear. The monitor writes its offered model there too (offered_model.yaml)."""
    for n in nodes:
        if n.exe == "actuator_node":
            n.params.setdefault("stop_file", str(log_dir / f"{n.name}.stop"))
        if n.exe == "monitor_node":  # the offered model beside the logs, as a model file
            n.params.setdefault("offer_file", str(log_dir / "offered_model.yaml"))


def launch(
    nodes: list[NodeSpec], duration: float, log_dir: Path | None = None, quiet: bool = False
) -> int:
    """Run the graph until the frame source ends, a node dies, Ctrl-C or duration + GRACE."""
    env = ros_environment()
    log_dir = log_dir or Path(tempfile.mkdtemp(prefix="vs-launch-"))
    log_dir.mkdir(parents=True, exist_ok=True)
    procs = Processes(env)
    keep_stops(nodes, log_dir)
    started: dict[str, subprocess.Popen] = {}
    interrupted = timed_out = False
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        for i, n in enumerate(nodes):
            if i == len(nodes) - 1:
                time.sleep(1.5)  # the others subscribe before the first frame
            started[n.name] = procs.start(
                n.exe, *n.args(), log=log_dir / f"{n.name}.log", env=n.env
            )
        for n in nodes:  # a composed node is its container
            for member in n.members:
                started[member] = started[n.name]
        # the run ends with the frame source, or with the experiment when there is one
        source = started.get("ident") or started.get("calibrate") or started[nodes[-1].name]
        # the sim may wait up to its start_timeout (10 s) for the graph before frame 0
        deadline = time.monotonic() + (duration + GRACE if duration > 0 else float("inf"))
        while True:
            if time.monotonic() >= deadline:
                timed_out = True
                break
            if source.poll() is not None:
                break
            died = [k for k, p in started.items() if p.poll() not in (None, 0)]
            if died:
                break
            time.sleep(0.05)
        time.sleep(1.0)  # last messages reach the recorder
    except KeyboardInterrupt:
        interrupted = True
    finally:
        members = _members(nodes)
        codes_before = {k: p.poll() for k, p in started.items() if k not in members}
        procs.stop_all()
        signal.signal(signal.SIGTERM, previous)
    failed = {k: c for k, c in codes_before.items() if c not in (None, 0)}
    if not quiet:
        for k, c in failed.items():
            tail = (log_dir / f"{k}.log").read_text().strip().splitlines()[-1:] or [""]
            print(death_line(k, c, tail[0]))
        print(f"vs launch: logs in {log_dir}")
    if timed_out and not quiet:
        print(
            f"vs launch: the graph did not finish {duration:g} s of run within "
            f"{duration + GRACE:g} s of wall time (a stalled frame source or a node that never "
            "connected): stopped it"
        )
    if failed or timed_out:
        return 1
    return 130 if interrupted else 0
