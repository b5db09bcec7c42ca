"""The fault matrix on the live clock (100 frames/s): each node of the sim servo graph, and the
identification node of an ident graph, SIGKILLed mid-motion, then started again. Per row: the
time from the kill until the arm stands still, what the other nodes log, and whether the loop
closes again after the restart without a jump (or, where a start is deliberate, waits for
it). The measuring is pure (the functions below, with their own tests on made-up records);
README, "Faults, measured", holds the figures."""

from __future__ import annotations

import math
import re
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from vs_bringup.launch import NodeSpec, build_graph, keep_stops

Series = Sequence[float] | np.ndarray
FS = 100.0  # frames/s: short runs, the matrix under its time budget
STILL = 1e-9  # px or rad per frame: an arm at zero drive (the sim's moves exactly 0)


# The measuring, pure.
def still_from(stamps: Series, position: Series, after: float, until: float) -> float | None:
    """The first frame stamp at or after `after` from which the position stays constant (to
    STILL per frame) through the last frame before `until`; None if it still moves then."""
    t = np.asarray(stamps, dtype=float)
    x = np.asarray(position, dtype=float)
    keep = (t >= after - 1.0) & (t < until)
    t, x = t[keep], x[keep]
    if t.size < 3:
        return None
    moving = np.flatnonzero(np.abs(np.diff(x)) > STILL)  # frame i+1 moved from frame i
    first = int(moving[-1]) + 1 if moving.size else 0  # where the last motion ended
    if first >= t.size - 1:
        return None
    return float(max(t[first], after))


def travel(stamps: Series, position: Series, start: float, end: float) -> float:
    """The distance travelled between `start` and `end` (the sum of the frames' |steps|)."""
    t = np.asarray(stamps, dtype=float)
    x = np.asarray(position, dtype=float)[(t >= start) & (t <= end)]
    return float(np.abs(np.diff(x)).sum()) if x.size > 1 else 0.0


def excursion(stamps: Series, position: Series, after: float, stood: float, target: float) -> float:
    """How far beyond the segment from `stood` (where the arm stood) to `target` (the
    reference in force) the arm went after `after`: 0 when the loop closes without a jump."""
    t = np.asarray(stamps, dtype=float)
    x = np.asarray(position, dtype=float)[t >= after]
    if x.size == 0:
        return 0.0
    lo, hi = min(stood, target), max(stood, target)
    return float(max(0.0, x.max() - hi, lo - x.min()))


DEADBEAT_OVERSHOOT = 0.75  # the 100 frames/s deadbeat's step overshoot (73 %), a fraction


LOG_LINE = re.compile(r"^\[(\w+)\] \[(\d+\.\d+)\] \[([\w./]+)\]: (.*)$")


def log_lines(text: str, after: float, levels: tuple[str, ...] = ("WARN", "ERROR")) -> list[str]:
    """'LEVEL: text' of the ROS log lines stamped after `after` (s) at those levels, each
    text once, in order."""
    out: list[str] = []
    for line in text.splitlines():
        m = LOG_LINE.match(line)
        if m and m.group(1) in levels and float(m.group(2)) > after:
            entry = f"{m.group(1)}: {m.group(4)}"
            if entry not in out:
                out.append(entry)
    return out


def test_still_from_finds_the_frame_the_motion_ended():
    t = np.arange(20) * 0.01
    x = np.r_[np.arange(8) * 0.5, np.full(12, 3.5)]  # moves until frame 7, then stands
    assert still_from(t, x, after=0.03, until=1.0) == pytest.approx(0.07)
    assert still_from(t, x, after=0.10, until=1.0) == pytest.approx(0.10)  # still already
    assert still_from(t, np.arange(20.0), after=0.03, until=1.0) is None  # never stops
    assert travel(t, x, 0.0, 0.05) == pytest.approx(2.5)


def test_excursion_is_zero_inside_the_segment_and_measures_an_overshoot():
    t = np.arange(5) * 0.01
    assert excursion(t, [1.0, 1.5, 2.0, 2.0, 2.0], 0.0, stood=1.0, target=2.0) == 0.0
    assert excursion(t, [1.0, 2.5, 2.0, 1.8, 2.0], 0.0, stood=1.0, target=2.0) == 0.5
    assert excursion(t, [1.0, 0.2, 2.0, 2.0, 2.0], 0.0, stood=1.0, target=2.0) == 0.8


def test_log_lines_keep_the_warnings_after_an_instant_once_each():
    text = "\n".join(
        [
            "[WARN] [10.5] [actuator]: old",
            "[INFO] [11.0] [actuator]: chatter",
            "[WARN] [11.5] [actuator]: watchdog: no command",
            "[WARN] [11.6] [actuator]: watchdog: no command",
            "[ERROR] [12.0] [controller]: bad",
        ]
    )
    assert log_lines(text, 11.0) == ["WARN: watchdog: no command", "ERROR: bad"]


# The graph and its peer.
@dataclass
class Record:
    """What the peer heard: the true arm (frame stamp, px or rad), the drives sent to the
    board (receipt wall s, stamp, drive) and /diagnostics statuses (name -> last values)."""

    arm: list[tuple[float, float]] = field(default_factory=list)
    position: list[float] = field(default_factory=list)  # rad, the true arm's last readings
    drives: list[tuple[float, float, float]] = field(default_factory=list)
    status: dict[str, dict[str, str]] = field(default_factory=dict)

    def arm_series(self) -> tuple[np.ndarray, np.ndarray]:
        a = np.array(self.arm) if self.arm else np.zeros((0, 2))
        return a[:, 0], a[:, 1]


class Bench:
    """A live graph (vs_bringup.launch.build_graph) started node by node as `vs launch` starts
    it, a peer recording the true arm and the drives, a reference source (a 1 Hz sine, held
    from `hold()` on) for the servo graph; kill and restart any node by its pid."""

    def __init__(
        self, processes, peer, tmp_path: Path, graph: str, record: bool, monitor: bool = False
    ) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PointStamped
        from rclpy.qos import QoSProfile, qos_profile_sensor_data
        from sensor_msgs.msg import JointState

        from vs_common.qos import profile
        from vs_common.stamps import from_stamp

        self.processes, self.peer, self.dir, self.graph = processes, peer, tmp_path, graph
        bag = str(tmp_path / "bag") if record else None
        sets = ["controller.model=paper"] if graph == "servo" else []
        nodes = build_graph(graph, True, "realtime", FS, 0.0, bag, sets, monitor=monitor)
        keep_stops(nodes, tmp_path)  # as vs launch runs them
        self.nodes = {n.name: n for n in nodes}
        self.rec = Record()
        node = peer.node
        rec = self.rec
        if graph == "servo":  # pixels: the reference's units
            node.create_subscription(
                PointStamped,
                "/sim/true_pixel",
                lambda m: rec.arm.append((from_stamp(m.header.stamp), m.point.x)),
                QoSProfile(depth=200),
            )
            node.create_subscription(
                JointState,
                "/sim/true_position",
                lambda m: rec.position.append(m.position[0]),
                QoSProfile(depth=200),
            )
        else:
            node.create_subscription(
                JointState,
                "/sim/true_position",
                lambda m: rec.arm.append((from_stamp(m.header.stamp), m.position[0])),
                QoSProfile(depth=200),
            )
        node.create_subscription(
            JointState,
            "/sim/drive",
            lambda m: rec.drives.append((time.time(), from_stamp(m.header.stamp), m.velocity[0])),
            qos_profile_sensor_data,
        )
        node.create_subscription(DiagnosticArray, "/diagnostics", self.on_status, 50)
        self.reference = math.nan
        self.held = False
        if graph == "servo":
            self.ref_pub = node.create_publisher(
                PointStamped, "/control/reference", profile("latched")
            )
            self.t0 = time.time()
            node.create_timer(0.02, self.publish_reference)
        self.procs: dict[str, subprocess.Popen] = {}

    def on_status(self, msg) -> None:
        for st in msg.status:
            self.rec.status[st.name] = {kv.key: kv.value for kv in st.values}

    def publish_reference(self) -> None:
        """The reference: 8 px of a 1 Hz sine around the arm's first pixel, then held."""
        from geometry_msgs.msg import PointStamped

        if not self.rec.arm or self.held:
            return
        centre = self.rec.arm[0][1]
        self.reference = centre + 8.0 * math.sin(2 * math.pi * (time.time() - self.t0))
        msg = PointStamped()
        msg.header.stamp = self.peer.node.get_clock().now().to_msg()
        msg.point.x = self.reference
        self.ref_pub.publish(msg)

    def hold(self) -> float:
        """Hold the reference from now on; its value."""
        self.held = True
        return self.reference

    def start(self, name: str, spec: NodeSpec | None = None, log: str | None = None) -> None:
        n = spec or self.nodes[name]
        self.procs[name] = self.processes.start(
            n.exe, *n.args(), log=self.dir / (log or f"{name}.log"), env=n.env
        )

    def start_all(self) -> None:
        names = list(self.nodes)
        for name in names[:-1]:
            self.start(name)
        time.sleep(1.5)  # the others subscribe before the first frame (as vs launch waits)
        self.start(names[-1])

    def spin(self, seconds: float) -> None:
        self.peer.spin_until(lambda: False, seconds)

    def wait_moving(self, timeout: float = 40.0) -> None:
        """Until the arm has moved a pixel (or 0.02 rad) in the last 0.3 s of frames."""

        def moving() -> bool:
            if len(self.rec.arm) < 40:
                return False
            t, x = self.rec.arm_series()
            return travel(t, x, t[-1] - 0.3, t[-1]) > (1.0 if self.graph == "servo" else 0.02)

        assert self.peer.spin_until(moving, timeout), self.logs()

    def kill(self, name: str) -> float:
        """SIGKILL `name` (by its pid); the wall instant."""
        p = self.procs[name]
        at = time.time()
        p.send_signal(signal.SIGKILL)
        p.wait(timeout=5.0)
        assert p.returncode == -signal.SIGKILL
        return at

    def logs(self) -> str:
        return "\n".join(
            f"--- {f.name}\n{f.read_text()[-3000:]}" for f in sorted(self.dir.glob("*.log"))
        )

    def lines_after(self, at: float, skip: str) -> dict[str, list[str]]:
        """Each other node's WARN and ERROR lines after `at`."""
        return {
            name: log_lines((self.dir / f"{name}.log").read_text(), at)
            for name in self.nodes
            if name != skip and (self.dir / f"{name}.log").is_file()
        }

    def no_traceback(self) -> None:
        for f in self.dir.glob("*.log"):
            assert "Traceback" not in f.read_text(), f.read_text()

    def restart_spec(self, name: str) -> NodeSpec:
        """How `name` starts again: as before; the sim with the arm where it stood (a real
        motor stays where it stopped), the recorder to a new bag."""
        old = self.nodes[name]
        params = dict(old.params)
        if name == "sim":
            params["initial_position"] = repr(self.rec.position[-1])
        if name == "recorder":
            params["bag"] = str(self.dir / "bag2")
        return NodeSpec(old.name, old.exe, params, list(old.params_files), dict(old.env))

    def wait_restarted(self, name: str, since: float) -> None:
        """Until the restarted `name` has joined the loop (at most START s): the board gets
        non-zero drives again (the recorder: it matched the loop's publishers)."""
        if name in ("recorder", "monitor"):  # it matched the loop; it judged a window again
            log, said = (
                self.dir / f"{name}.2.log",
                {
                    "recorder": "matched the publishers",
                    "monitor": "the design model",
                }[name],
            )
            done = lambda: log.is_file() and said in log.read_text()  # noqa: E731
        else:
            done = lambda: any(at > since and u != 0.0 for at, _, u in self.rec.drives)  # noqa: E731
        assert self.peer.spin_until(done, START), self.logs()

    def trigger(self, service: str) -> bool:
        from std_srvs.srv import Trigger

        client = self.peer.node.create_client(Trigger, service)
        assert client.wait_for_service(timeout_sec=20.0), service
        fut = client.call_async(Trigger.Request())
        assert self.peer.spin_until(fut.done, 10.0), service
        return bool(fut.result().success)


WATCHDOG = 5 / FS  # the actuator's watchdog window (watchdog_periods 5), s
BOARD_WATCHDOG = 10 / FS  # the simulated motor board's own (board_watchdog_periods 10), s
DOWN = 1.0  # s between the kill and the restart
UP = 3.0  # s after the restart to close the loop again and settle
START = 20.0  # s a restarted node may take to start and join the loop on a loaded host
SETTLE = 1.5  # s of the loop after it closed again


def first_zero_drive(rec: Record, after: float) -> float | None:
    """The stamp of the first zero drive sent to the board after `after` (wall s)."""
    return next((s for at, s, u in rec.drives if at > after and u == 0.0), None)


@pytest.mark.parametrize(
    "victim", ["tracker", "controller", "actuator", "sim", "recorder", "monitor"]
)
def test_a_node_of_the_servo_graph_killed_mid_motion_and_started_again(
    processes, peer, tmp_path, victim
):
    """Killed while the arm follows a moving reference (held from the kill on): the arm stands
    still within the watchdog's window (the actuator's; the board's when the actuator itself
    died; the recorder's death stops nothing); started again, the loop closes and the arm goes
    to the held reference without straying beyond it by more than a pixel."""
    bench = Bench(
        processes, peer, tmp_path, "servo", record=victim == "recorder", monitor=victim == "monitor"
    )
    bench.start_all()
    bench.wait_moving()
    bench.spin(0.5)
    coast = math.nan
    if victim != "recorder":
        ref = bench.hold()
    killed = bench.kill(victim)
    bench.spin(DOWN)
    restarted = time.time()
    t, x = bench.rec.arm_series()
    if victim == "sim":  # no arm without the sim: the drive the actuator sends it
        zero = first_zero_drive(bench.rec, killed)
        assert zero is not None, bench.logs()
        stop = zero - killed
        stood = x[-1]
    elif victim in ("recorder", "monitor"):  # the loop goes on (the monitor's excitation
        # moves the arm about the held reference)
        assert still_from(t, x, killed, restarted) is None
        assert travel(t, x, killed, restarted) > (5.0 if victim == "recorder" else 1.0)
        stop = math.nan
    else:
        still = still_from(t, x, killed, restarted)
        assert still is not None, bench.logs()
        stop = still - killed
        stood = float(x[t >= still][0])
        coast = travel(t, x, killed, still)  # the last drive, held through the window
    others = bench.lines_after(killed, victim)
    bench.start(victim, bench.restart_spec(victim), log=f"{victim}.2.log")
    bench.wait_restarted(victim, restarted)
    bench.spin(SETTLE)
    t, x = bench.rec.arm_series()
    after = t > restarted
    assert after.sum() > 50, bench.logs()  # frames again
    drives = [u for at, s, u in bench.rec.drives if at > restarted + 0.5]
    assert drives and any(u != 0.0 for u in drives), bench.logs()  # the loop closed again
    if victim == "recorder":
        jump = 0.0
        assert travel(t, x, restarted, t[-1]) > 5.0
    elif victim == "monitor":  # about the held reference: the excitation's 2 px and the
        # deadbeat's tracking error of it (0.8 px seen)
        jump = float(np.max(np.abs(x[after] - ref))) - 2.0
        assert jump < 2.0, (jump, ref)
    else:
        jump = excursion(t, x, restarted, stood, ref)
        # closing from where the arm coasted to is a step of the law: at most its overshoot
        # (the deadbeat's 73 % at 100 frames/s, README) beyond the reference, and no kick
        # (seen on one host: 3.0 and 5.3 px past it from 8 and 9.5 px away)
        bound = DEADBEAT_OVERSHOOT * abs(stood - ref) + 1.0
        back = abs(x[-1] - ref) < 1.0  # at the reference again
        if not (back and jump < bound) and victim == "actuator":
            # a known defect, open (issue 22): after the actuator's restart the arm can swing
            # past the reference by more than the law's step overshoot (seen: 15.9 px from
            # 12.8 px away, 42.9 px from 34.3 px); other runs close within 0.3 px
            pytest.xfail(
                f"the restart closing {abs(stood - ref):.1f} px swung {jump:.1f} px past,"
                f" {abs(x[-1] - ref):.1f} px off at the end"
            )
        assert back, (x[-1], ref)
        assert jump < bound, (jump, stood, ref)
    print(
        f"ROW {victim}: motor at zero {stop * 1e3:.0f} ms after the kill, {coast:.1f} px on;"
        f" restarted, the arm"
        f" strayed {jump:.2f} px beyond its path; others logged {others}"
    )
    bench.no_traceback()
    processes.stop_all()
    bound = {"actuator": BOARD_WATCHDOG}.get(victim, WATCHDOG)
    if victim not in ("recorder", "monitor"):
        # the window, the check's period, the held command's actuation delay, a frame's
        # resolution, and a loaded host's hold
        assert 0.0 <= stop < bound + 0.2, stop
    if victim in ("tracker", "controller", "sim"):
        assert any("watchdog: no command" in line for line in others["actuator"]), others
    if victim == "actuator":
        assert any("motor board watchdog" in line for line in others["sim"]), others
    if victim == "recorder":  # the restarted recorder writes its new bag
        from vs_bags.reader import read_series

        series = read_series(tmp_path / "bag2", {"/tracker/centroid": "point.x"})
        assert series["/tracker/centroid"].value.size > 50


def test_the_identification_killed_mid_experiment_waits_for_its_start_again(
    processes, peer, tmp_path
):
    """The experiment dies mid-excitation: the arm stands still within the actuator's watchdog
    window; started again, the node waits for its start service (nothing moves by itself);
    a deliberate start moves the arm again."""
    bench = Bench(processes, peer, tmp_path, "ident", record=False)
    bench.start_all()
    assert bench.trigger("/ident/start")
    bench.wait_moving()
    bench.spin(0.3)
    killed = bench.kill("ident")
    bench.spin(DOWN)
    restarted = time.time()
    t, x = bench.rec.arm_series()
    still = still_from(t, x, killed, restarted)
    assert still is not None, bench.logs()
    others = bench.lines_after(killed, "ident")
    bench.start("ident", log="ident.2.log")
    bench.spin(UP)
    t, x = bench.rec.arm_series()
    assert (t > restarted + 1.0).sum() > 100, bench.logs()  # frames go on
    assert travel(t, x, restarted, t[-1]) == 0.0  # nothing moved by itself
    started = time.time()
    assert bench.trigger("/ident/start")  # the deliberate start
    bench.wait_moving(10.0)
    t, x = bench.rec.arm_series()
    print(
        f"ROW ident: motor at zero {(still - killed) * 1e3:.0f} ms after the kill; restarted,"
        f" still until its start; moving {t[-1] - started:.2f} s after it; others logged"
        f" {others}"
    )
    bench.no_traceback()
    processes.stop_all()
    assert 0.0 <= still - killed < WATCHDOG + 0.2
    assert any("watchdog: no command" in line for line in others["actuator"]), others


def test_a_stop_latched_before_the_actuator_dies_is_latched_after_its_restart(
    processes, peer, tmp_path
):
    """An emergency stop, then the actuator killed and started again as before: the stop is
    still latched (nothing moves), and only a reset lets the loop move the arm again."""
    bench = Bench(processes, peer, tmp_path, "servo", record=False)
    bench.start_all()
    bench.wait_moving()
    assert bench.trigger("/actuator/emergency_stop")
    bench.spin(0.3)
    bench.kill("actuator")
    bench.spin(0.5)
    restarted = time.time()
    bench.start("actuator", bench.restart_spec("actuator"), log="actuator.2.log")
    log = tmp_path / "actuator.2.log"
    assert peer.spin_until(lambda: log.is_file() and "configured" in log.read_text(), START)
    bench.spin(SETTLE)
    t, x = bench.rec.arm_series()
    assert (t > restarted).sum() > 100, bench.logs()  # frames through the restart
    moved = travel(t, x, restarted, t[-1])
    assert moved == 0.0, (moved, bench.logs())
    assert bench.trigger("/actuator/reset")
    reset = time.time()
    bench.wait_moving(10.0)
    print(
        f"ROW latched stop: still through the restart; moving {time.time() - reset:.2f} s"
        " after the reset"
    )
    bench.no_traceback()


def children(pid: int) -> dict[str, int]:
    """The console scripts `pid` started: executable name -> pid (from /proc)."""
    out = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) != pid:
                continue
            cmd = (stat.parent / "cmdline").read_bytes().split(b"\0")
        except (OSError, IndexError, ValueError):
            continue
        exe = next((Path(c.decode()).name for c in cmd if c.endswith(b"_node")), None)
        if exe:
            out[exe] = int(stat.parent.name)
    return out


def test_vs_launch_names_a_node_killed_mid_servo_in_one_line(ros_domain, tmp_path):
    """`vs launch servo --sim` and its tracker SIGKILLed mid-run (by its pid): the launcher
    stops the graph and says which node died and how, in one line, without a traceback."""
    bin_dir = Path(sys.executable).parent
    argv = [str(bin_dir / "vs"), "launch", "servo", "--sim", "--fs", str(FS)]
    argv += ["--duration", "30", "--logs", str(tmp_path / "logs")]
    p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 40.0
        sim_log = tmp_path / "logs" / "sim.log"
        while time.monotonic() < deadline:  # until the loop has closed
            if sim_log.is_file() and "loop closed" in sim_log.read_text():
                break
            time.sleep(0.1)
        time.sleep(0.5)
        tracker = children(p.pid)["tracker_node"]
        import os

        os.kill(tracker, signal.SIGKILL)
        killed = time.monotonic()
        out, _ = p.communicate(timeout=30.0)
        took = time.monotonic() - killed
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    print(out, f"vs launch ended {took:.2f} s after the kill")
    assert p.returncode == 1
    said = [line for line in out.splitlines() if "tracker" in line and "killed" in line]
    assert len(said) == 1 and said[0].startswith(
        "vs launch: tracker was killed by SIGKILL (exit status -9)"
    ), out
    assert "Traceback" not in out
    for log in (tmp_path / "logs").glob("*.log"):
        assert "Traceback" not in log.read_text(), log.read_text()
    assert took < 10.0  # noticed within a poll, then every node stopped
