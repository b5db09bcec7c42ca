"""The closed visual loop as separate processes: Fig. 10 and 11 from a recorded bag, the
watchdog when the controller dies, complete bags, and bad input to `vs launch`."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from vs_bags.reader import read_series
from vs_bringup.launch import build_graph
from vs_experiments.servo_report import servo_report

BIN = Path(sys.executable).parent


def vs(*argv: str, timeout: float = 90.0) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "vs"), *argv], capture_output=True, text=True, timeout=timeout)


def test_deadbeat_with_camera_model_settles_and_without_it_diverges_safely(ros_domain, tmp_path):
    good = vs(
        "launch",
        "servo",
        "--sim",
        "--fs",
        "100",
        "--clock",
        "lockstep",
        "--duration",
        "1.2",
        "--record",
        str(tmp_path / "with"),
        "--logs",
        str(tmp_path / "l1"),
    )
    assert good.returncode == 0, good.stdout + good.stderr
    rep = servo_report(str(tmp_path / "with"))
    assert len(rep.steps) == 2
    assert all(s.settling is not None and s.settling < 0.1 for s in rep.steps)  # Fig. 10
    bad = vs(
        "launch",
        "servo",
        "--sim",
        "--fs",
        "100",
        "--clock",
        "lockstep",
        "--duration",
        "1.2",
        "--record",
        str(tmp_path / "without"),
        "--logs",
        str(tmp_path / "l2"),
        "--set",
        "controller.model=paper-no-camera",
        "--set",
        "actuator.command_limit=40.0",
        "--set",
        "actuator.position_min=-0.6",
        "--set",
        "actuator.position_max=0.6",
    )
    assert bad.returncode == 0, bad.stdout + bad.stderr
    rep = servo_report(str(tmp_path / "without"))
    assert all(s.settling is None for s in rep.steps)  # Fig. 11: unstable
    applied = read_series(tmp_path / "without", {"/actuator/applied": "velocity[0]"})
    assert np.max(np.abs(applied["/actuator/applied"].value)) <= 40.0  # the limits held
    log = (tmp_path / "l2" / "actuator.log").read_text()
    assert "'clipped'" in log


def test_a_run_without_a_recording_prints_each_nodes_closing_line(ros_domain, tmp_path):
    """`vs launch servo` without --record used to print nothing about the run: now each node's
    closing summary (lockstep: 121 frames of a 1.2 s run at 100 frames/s)."""
    p = vs("launch", "servo", "--sim", "--clock", "lockstep", "--duration", "1.2")
    assert p.returncode == 0, p.stdout + p.stderr
    out = p.stdout
    # a frame whose command was lost at start-up is resent (lockstep): the tracker and the
    # actuator may see a few images and commands twice; the sim publishes each frame once
    tracked = re.search(r"  tracker: tracked (\d+) images; 0 missing between stamps", out)
    assert tracked and int(tracked.group(1)) >= 121, out
    assert "  controller: 121 commands: 0 with the law held, 0 with the marker lost" in out, out
    assert re.search(r"  actuator: actuator stopped; decisions: \{'ok': \d+", out), out
    assert "  sim: run complete at frame 120 (duration): 121 frames published" in out, out
    assert "vs launch: error" not in out


def test_recorded_bag_is_complete_for_the_independent_mcap_reader(ros_domain, tmp_path):
    p = vs(
        "launch",
        "servo",
        "--sim",
        "--fs",
        "200",
        "--clock",
        "lockstep",
        "--duration",
        "0.5",
        "--record",
        str(tmp_path / "bag"),
        "--logs",
        str(tmp_path / "logs"),
    )
    assert p.returncode == 0, p.stdout + p.stderr
    files = list((tmp_path / "bag").glob("*.mcap"))
    assert len(files) == 1
    counts: Counter = Counter()
    with open(files[0], "rb") as f:
        for _, channel, _ in make_reader(f).iter_messages():
            counts[channel.topic] += 1
    frames = 101  # frames 0..100 at 200 frames/s for 0.5 s
    sim_log = (tmp_path / "logs" / "sim.log").read_text()
    assert f"run complete at frame {frames - 1} (duration): {frames} frames published" in sim_log
    assert counts["/sim/true_position"] == frames, counts
    # the loop's topics: one message per frame, plus any frame the lockstep sim had to resend
    # (same stamp) because a message was lost; every frame is there
    loop = ("/actuator/encoder", "/tracker/centroid", "/control/command")
    series = read_series(tmp_path / "bag", dict.fromkeys(loop, "header.stamp.sec"))
    for topic in loop:
        assert np.unique(series[topic].stamp).size == frames, (topic, counts)
        assert frames <= counts[topic] <= frames + sim_log.count("resent"), (topic, counts)


def test_killing_the_controller_trips_the_watchdog(processes, peer, tmp_path):
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    commands = []
    peer.node.create_subscription(
        JointState, "/control/command", commands.append, qos_profile_sensor_data
    )
    nodes = build_graph("servo", True, "realtime", 100.0, 0.0, str(tmp_path / "bag"), [])
    procs = {}
    for n in nodes:
        if n.name == "sim":
            time.sleep(1.5)
        procs[n.name] = processes.start(n.exe, *n.args(), log=tmp_path / f"{n.name}.log")
    assert peer.spin_until(lambda: len(commands) > 100, 60.0), "the loop never ran"
    procs["controller"].send_signal(signal.SIGKILL)
    peer.spin_until(lambda: False, 1.0)
    processes.stop_all()
    applied = read_series(
        tmp_path / "bag", {"/actuator/applied": "velocity[0]", "/control/command": "velocity[0]"}
    )
    cmd, out = applied["/control/command"], applied["/actuator/applied"]
    assert out.value[-1] == 0.0  # the last drive applied is zero
    # when the actuator zeroed the drive: its own log line's time (the recorder may miss a
    # best-effort message), against the last command the recorder saw
    log = (tmp_path / "actuator.log").read_text()
    import re

    trips = [
        float(t)
        for t in re.findall(
            r"\[WARN\] \[(\d+\.\d+)\] \[actuator\]: watchdog: no command for 5 frame", log
        )
    ]
    after_kill = [t for t in trips if t > cmd.received[-1]]  # earlier trips: gaps in the run
    assert after_kill, log
    gap = after_kill[0] - cmd.received[-1]
    print(f"watchdog tripped {gap:.3f} s after the last recorded command")
    # watchdog: 5 frame periods (50 ms), checked every frame period on its own thread: measured
    # 0.042-0.066 s, but once in 57 runs 1.01 s: a publish blocked in Fast DDS held the whole
    # process (README, "Stalls in the DDS layer"; asynchronous publication removes it at a
    # latency cost). So this bound proves the watchdog fires; the actuator reports late
    # checks, and the board's own watchdog is the backstop (next test).
    assert 0.0 < gap < 1.5, f"watchdog {gap:.3f} s after the last command"
    assert "watchdog: no command for 5 frame periods" in log


def test_killing_the_actuator_the_motor_boards_own_watchdog_stops_the_motor(
    processes, peer, tmp_path
):
    """The backstop: the actuator process dies with a drive applied; the (simulated) motor
    board zeroes it after board_watchdog_periods = 10 frame periods (0.1 s at 100 frames/s)."""
    from rclpy.qos import QoSProfile, qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    from vs_common.stamps import to_stamp

    processes.start(
        "sim_node",
        *("--ros-args", "-p", "frame_rate:=100.0", "-p", "wait_image_subscribers:=0"),
        log=tmp_path / "sim.log",
    )
    actuator = processes.start(
        "actuator_node",
        # its own watchdog and staleness check out of the way: only the board can stop it
        *("--ros-args", "-p", "frame_rate:=100.0", "-p", "driver:=sim", "-p", "autostart:=true"),
        *("-p", "watchdog_periods:=1000", "-p", "max_command_age:=1000.0"),
        log=tmp_path / "actuator.log",
    )
    truth: list[tuple[float, float]] = []  # (frame stamp, true position), wall s
    drives: list[float] = []  # wall s of each drive the actuator sent
    node = peer.node
    node.create_subscription(
        JointState,
        "/sim/true_position",
        lambda m: truth.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.position[0])),
        QoSProfile(depth=100),
    )
    node.create_subscription(
        JointState, "/sim/drive", lambda m: drives.append(time.time()), qos_profile_sensor_data
    )
    pub = node.create_publisher(JointState, "/control/command", qos_profile_sensor_data)
    t0, sent = time.time(), [-1]

    def command() -> None:
        # one command per frame of the 100 frames/s grid, stamped with the frame's instant as
        # a controller stamps it with its image's, the frames a late timer missed sent with
        # it: the stamps' spacing is the frame period (a loaded Python peer's gaps of 15 ms
        # made the actuator's frame-rate check latch a stop before the arm ever turned)
        k = round((time.time() - t0) / 0.01)
        for j in range(max(sent[0] + 1, k - 20), k + 1):
            msg = JointState()
            msg.header.stamp = to_stamp(t0 + j * 0.01)
            msg.velocity = [0.5]  # K_M = 1 rad/s per unit: the arm turns at 0.5 rad/s
            pub.publish(msg)
        sent[0] = max(sent[0], k)

    timer = node.create_timer(0.01, command)
    # the arm turning, not only messages flowing (the sim may match the actuator last)
    ok = peer.spin_until(lambda: len(drives) > 50 and truth and truth[-1][1] > 0.05, 60.0)
    assert ok, (tmp_path / "actuator.log").read_text()
    killed_at = time.time()
    actuator.send_signal(signal.SIGKILL)
    # frames well past the kill (a held sim process delivers them late, with their stamps)
    assert peer.spin_until(lambda: truth[-1][0] > killed_at + 0.5, 20.0)
    timer.cancel()
    stamps, pos = np.array(truth).T
    assert pos[-1] > pos[0] + 0.02  # it was turning
    processes.stop_all()
    log = (tmp_path / "sim.log").read_text()
    # the board's own account (wall-clock s): "drive 0 from X s (last command at Y s)"; a
    # sim process held after the kill drops the frames it missed, so the truth's frames
    # cannot time the stop more finely than that hold (seen: 0.5 s in a full test run)
    import re

    found = re.findall(r"drive 0 from (\d+\.\d+) s \(last command at (\d+\.\d+) s\)", log)
    assert found, log
    stop, last = (float(x) for x in found[-1])
    print(f"board stopped the motor {stop - killed_at:.3f} s after the kill")
    # board_watchdog_periods (10) frame periods; the log prints each instant to 1 us
    assert abs(stop - last - 0.1) < 3e-6
    assert 0.0 < stop - killed_at < 0.5
    # and the motor stood still from then on, in every frame delivered after it
    after = stamps > stop + 1e-3
    assert after.any() and np.ptp(pos[after]) < 1e-12


def test_bad_launch_input(ros_domain, tmp_path):
    p = vs("launch", "dance", "--sim")
    assert p.returncode == 2 and "unknown graph 'dance'" in p.stderr
    p = vs("launch", "servo", "--clock", "lockstep")
    assert p.returncode == 2 and "needs --sim" in p.stderr
    (tmp_path / "exists").mkdir()
    p = vs("launch", "servo", "--sim", "--record", str(tmp_path / "exists"))
    assert p.returncode == 2 and "already exists" in p.stderr
    p = vs(
        "launch",
        "sense",
        "--sim",
        "--duration",
        "0.3",
        "--set",
        "tracker.bogus=1",
        "--logs",
        str(tmp_path / "logs"),
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert "unknown parameter 'bogus' ignored" in (tmp_path / "logs" / "tracker.log").read_text()


@pytest.mark.parametrize(
    "layout, log",
    [
        (["--composed"], "composed.log"),  # every node in one process
        (["--compose", "tracker,controller,actuator"], "container.log"),  # the loop in one
        (["--compose", "loop"], "container.log"),  # with the sim: delivered in the process
    ],
)
def test_composed_graph_with_a_parameter_file(ros_domain, tmp_path, layout, log):
    params = tmp_path / "params.yaml"
    params.write_text("controller:\n  ros__parameters:\n    kind: rst\n    integrator: true\n")
    p = vs(
        "launch",
        "servo",
        "--sim",
        "--fs",
        "500",
        "--clock",
        "lockstep",
        "--duration",
        "1.2",
        "--record",
        str(tmp_path / "bag"),
        *layout,
        "--params-file",
        str(params),
        "--logs",
        str(tmp_path / "logs"),
    )
    assert p.returncode == 0, p.stdout + p.stderr
    log = (tmp_path / "logs" / log).read_text()
    assert "rst for an actuation delay of 0 ms: u[k]" in log
    if layout != ["--compose", "tracker,controller,actuator"]:  # the frame source inside
        (line,) = [x for x in log.splitlines() if "intra-process delivery on" in x]
        for topic in ("/camera/image_raw", "/tracker/centroid", "/control/command", "/sim/drive"):
            assert topic in line
    rep = servo_report(str(tmp_path / "bag"))
    assert all(s.settling is not None and 0.08 < s.settling < 0.15 for s in rep.steps)  # Fig. 12


def test_recorder_stopped_by_sigterm_leaves_a_complete_bag(processes, peer, tmp_path):
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    rec = processes.start(
        "recorder_node", "-p", f"bag:={tmp_path / 'bag'}", log=tmp_path / "recorder.log"
    )
    pub = peer.node.create_publisher(JointState, "/actuator/encoder", qos_profile_sensor_data)
    assert peer.spin_until(lambda: pub.get_subscription_count() > 0, 30.0)
    peer.spin_until(lambda: False, 0.5)  # both sides matched
    for k in range(50):
        msg = JointState()
        msg.header.stamp.sec = k
        msg.position = [0.01 * k]
        pub.publish(msg)
        peer.spin_until(lambda: False, 0.005)
    peer.spin_until(lambda: False, 0.5)
    rec.send_signal(signal.SIGTERM)
    assert rec.wait(timeout=10) == 0
    (mcap_file,) = (tmp_path / "bag").glob("*.mcap")
    with open(mcap_file, "rb") as f:  # (the recorder's own status on /diagnostics beside)
        n = sum(1 for _ in make_reader(f).iter_messages(topics=["/actuator/encoder"]))
    assert n == 50
    series = read_series(tmp_path / "bag", {"/actuator/encoder": "position[0]"})
    assert np.allclose(series["/actuator/encoder"].value, 0.01 * np.arange(50))


def test_a_recorder_that_falls_behind_loses_nothing(processes, peer, tmp_path):
    """A burst it cannot write as fast as it comes (a stall of the recorder's process looks
    the same): its subscription queue (2000 per topic) holds the backlog. On a reliable topic
    (the sim's ground truth): a best-effort burst of 1500 back-to-back datagrams can also be
    lost in the UDP transport itself (seen: 6 to 110 of 1500), which no queue of the recorder's
    can help."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    rec = processes.start(
        "recorder_node", "-p", f"bag:={tmp_path / 'bag'}", log=tmp_path / "recorder.log"
    )
    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=2000, reliability=ReliabilityPolicy.RELIABLE
    )
    pub = peer.node.create_publisher(JointState, "/sim/true_position", qos)
    assert peer.spin_until(lambda: pub.get_subscription_count() > 0, 30.0)
    peer.spin_until(lambda: False, 0.5)  # both sides matched
    n = 1500
    for k in range(n):  # back to back: much faster than the recorder writes
        msg = JointState()
        msg.header.stamp.sec = k
        msg.position = [float(k)]
        pub.publish(msg)
    peer.spin_until(lambda: False, 3.0)
    rec.send_signal(signal.SIGINT)
    assert rec.wait(timeout=20) == 0
    series = read_series(tmp_path / "bag", {"/sim/true_position": "position[0]"})
    assert np.array_equal(series["/sim/true_position"].value, np.arange(n, dtype=float))


def test_at_1000_frames_per_second_the_bag_accounts_for_every_frame(ros_domain, tmp_path):
    """Issue 24's run, 2 s of it: every frame the sim published is in the bag or counted as
    the recorder's loss (its sequence gaps, kept in the bag's metadata), and the launcher says
    a loss as the recorder's, never as "the loop did not run"."""
    from vs_bags.reader import recorder_losses, topic_counts
    from vs_bringup.launch import frames_published

    bag, logs = tmp_path / "bag", tmp_path / "logs"
    r = vs(
        *("launch", "servo", "--sim", "--fs", "1000", "--duration", "2", "--record", str(bag)),
        *("--set", "controller.kind=rst", "--set", "controller.integrator=true"),
        *("--logs", str(logs)),
        timeout=120.0,
    )
    published = frames_published(logs)
    assert published is not None and published > 1800, r.stdout + r.stderr
    in_bag = topic_counts(bag)["/actuator/encoder"]
    lost = recorder_losses(bag)
    assert lost is not None
    assert in_bag + lost["/actuator/encoder"] == published, (in_bag, lost, published)
    assert "the loop did not run" not in r.stdout
    closing = [x for x in (logs / "recorder.log").read_text().splitlines() if "bag closed" in x]
    assert len(closing) == 1 and "us per message" in closing[0]
    said = [x for x in r.stdout.splitlines() if "the recorder lost" in x]
    if in_bag < published or any(lost.values()):
        assert said and f"the recorder lost {published - in_bag} of {published} frames" in said[0]
    else:
        assert said == []


def test_launch_exits_non_zero_when_a_node_dies(ros_domain, tmp_path):
    p = vs(
        "launch",
        "sense",
        "--sim",
        "--duration",
        "1.0",
        "--set",
        "tracker.threshold=999",
        "--logs",
        str(tmp_path),
    )
    assert p.returncode == 1
    assert "tracker exited with status 2" in p.stdout


def test_emergency_stop_service_latches_zero_until_reset(processes, peer, tmp_path):
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger

    processes.start(
        "actuator_node",
        *("-p", "max_command_age:=1000.0", "-p", "autostart:=true"),
        log=tmp_path / "actuator.log",
    )
    node = peer.node
    applied: list[JointState] = []
    node.create_subscription(
        JointState, "/actuator/applied", applied.append, qos_profile_sensor_data
    )
    cmd = node.create_publisher(JointState, "/control/command", qos_profile_sensor_data)
    stop = node.create_client(Trigger, "/actuator/emergency_stop")
    reset = node.create_client(Trigger, "/actuator/reset")
    assert stop.wait_for_service(timeout_sec=30) and reset.wait_for_service(timeout_sec=30)
    assert peer.spin_until(lambda: cmd.get_subscription_count() > 0, 30.0)
    peer.spin_until(lambda: False, 0.5)

    def send(u: float) -> JointState:
        n = len(applied)
        m = JointState()
        m.header.stamp = node.get_clock().now().to_msg()
        m.velocity = [u]
        for _ in range(10):
            cmd.publish(m)
            if peer.spin_until(lambda: len(applied) > n, 0.5):
                break
        return applied[-1]

    assert send(3.0).velocity[0] == 3.0
    fut = stop.call_async(Trigger.Request())
    assert peer.spin_until(fut.done, 10.0) and fut.result().success
    out = send(3.0)
    assert (out.name[0], out.velocity[0]) == ("estop", 0.0)
    fut = reset.call_async(Trigger.Request())
    assert peer.spin_until(fut.done, 10.0)
    assert send(2.0).velocity[0] == 2.0
    assert "EMERGENCY STOP (service)" in (tmp_path / "actuator.log").read_text()


def test_an_orphaned_node_stops_instead_of_publishing_for_ever(ros_domain, tmp_path):
    """A node whose starter died (a crashed test run, a SIGKILLed launcher) once kept
    publishing on its domain and polluted a later run's bag; with VS_STOP_WITH_PARENT=1 (set
    by Processes for every node) it stops by itself."""
    import os

    pid_file, log = tmp_path / "pid", tmp_path / "sim.log"
    starter = (
        f"VS_STOP_WITH_PARENT=1 {BIN / 'sim_node'} --ros-args -p wait_image_subscribers:=0"
        f" > {log} 2>&1 & echo $! > {pid_file}; sleep 3"
    )
    subprocess.run(["bash", "-c", starter], timeout=30)  # the starter exits; its node lives on
    pid = int(pid_file.read_text())
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline and os.path.exists(f"/proc/{pid}"):
        time.sleep(0.1)
    alive = os.path.exists(f"/proc/{pid}")
    if alive:  # never leave it running, whatever the verdict
        os.kill(pid, signal.SIGKILL)
    assert not alive, log.read_text()
    assert "the process that started this one is gone: stopping" in log.read_text()
