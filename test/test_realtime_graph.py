"""The loop on the live clock (separate processes, wall-clock frames, the actuator applying each
command a fixed delay after its image's instant), judged from the recorded bag: Fig. 10 and
Fig. 12 settle, and a CPU hog beside the graph neither destabilises it nor lets a stale
command reach the motor. Bounds are the physics' (settling, limits), not timing. A settling
run is required of a machine that lets the loop keep its schedule: a run that fails with faults
counted against the schedule (a shared CI machine held a process for 13 ms at 100 frames/s) is
run again, at most three times; one that fails without any is a failure at once."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from vs_bags.reader import read_series
from vs_experiments.servo_report import servo_report

BIN = Path(sys.executable).parent


def live_servo(
    tmp_path: Path, fs: float, duration: float, *sets: str, code: int = 0, said: list | None = None
) -> dict:
    """`vs launch servo --sim --clock realtime` with a recording; its JSON report. The exit
    status must be `code`; `said` (if given) receives the printed lines."""
    report = tmp_path / "report.json"
    argv = ["launch", "servo", "--sim", "--clock", "realtime", "--fs", str(fs)]
    argv += ["--duration", str(duration), "--record", str(tmp_path / "bag")]
    argv += ["--logs", str(tmp_path / "logs"), "--json", str(report)]
    for s in sets:
        argv += ["--set", s]
    p = subprocess.run(
        [str(BIN / "vs"), *argv], capture_output=True, text=True, timeout=duration + 90.0
    )
    print(p.stdout)
    assert p.returncode == code, p.stdout + p.stderr
    if said is not None:
        said += p.stdout.splitlines()
    return json.loads(report.read_text())


def unsettled(steps: list[dict], bound: float) -> list[dict]:
    """The steps that did not settle within `bound` s (and a count other than 2 is a failure)."""
    assert len(steps) == 2, steps
    return [s for s in steps if s["settling"] is None or s["settling"] >= bound]


def timing_faults(rep: dict) -> dict[str, float]:
    """What the run's nodes counted against the loop's schedule: frames the sim dropped, frame
    instants without a drive, drives after their instant, images the tracker skipped, commands
    after their instant at the actuator. Empty when every instant got its drive on time."""
    faults: dict[str, float] = {}
    for node, keys in (
        # the sim's own verdict first: the windows of the run it found the host overloaded in
        ("sim", ("overloaded_windows", "frames_dropped", "drive_instants_missing", "drives_late")),
        ("tracker", ("images_missing",)),
        ("actuator", ("commands_late",)),
    ):
        values: dict[str, str] = next(
            (v for k, v in rep["status"].items() if k.endswith(node)), {}
        )
        for key in keys:
            if float(values.get(key, 0)) > 0:
                faults[f"{node}.{key}"] = float(values[key])
    return faults


def settles_on_a_run_that_holds_its_schedule(
    tmp_path: Path, bound: float, run, measure, runs: int = 3
) -> dict:
    """The physics' claim, on the live clock: the loop settles within `bound` when the machine
    lets it keep its schedule. A run that does not settle although its nodes counted no fault
    against the schedule fails at once (that is the controller's or the model's failure). A run
    that does not settle and counted faults (a shared machine held a process beyond the
    actuation delay: drives late or missing, which the deadbeat tolerates only up to 0.36 T) is
    run again, at most `runs` times in all; the test fails if no run settles. The faults of every
    failed run are printed. Returns the report of the run that settled."""
    tried = []
    for attempt in range(runs):
        where = tmp_path / f"run{attempt}"
        where.mkdir()
        rep = run(where)
        late = unsettled(measure(where, rep), bound)
        if not late:
            return rep
        faults = timing_faults(rep)
        assert faults, f"did not settle within {bound} s with no fault against the schedule: {late}"
        tried.append((late, faults))
        print(f"run {attempt + 1}: not settled within {bound} s ({late}) with {faults}: again")
    raise AssertionError(f"no run of {runs} settled within {bound} s: {tried}")


def deadbeat_steps(bag: Path) -> list[dict]:
    """Settling in a 5 % band: the ramp-target deadbeat's noise gain leaves the centroid
    wiggling by about +-0.3 px (0.15 px std) after it has reached the step in 4 samples, in
    lockstep too; a 2 % band (0.2 px) is 1.3 std, and its settling time a lottery."""
    rep = servo_report(str(bag), band=0.05)
    return [st.__dict__ for st in rep.steps]


def test_deadbeat_at_100_frames_per_second_settles_on_the_live_clock(ros_domain, tmp_path):
    """Fig. 10 live: the deadbeat designed with the camera model and the actuator's one-frame
    actuation delay settles in 4 samples (40 ms) by design; the bag must show < 0.1 s."""
    rep = settles_on_a_run_that_holds_its_schedule(
        tmp_path,
        0.1,
        lambda where: live_servo(where, 100.0, 1.3),
        lambda where, rep: deadbeat_steps(where / "bag"),
    )
    actuator = next(v for k, v in rep["status"].items() if k.endswith("actuator"))
    assert float(actuator["actuation_delay_s"]) == 0.01  # one frame period, designed for
    logs = [p.read_text() for p in tmp_path.glob("run*/logs/controller.log")]
    assert all("deadbeat for an actuation delay of 10 ms" in log for log in logs)


def test_rst_with_integrator_at_500_frames_per_second_settles_on_the_live_clock(
    ros_domain, tmp_path
):
    """Fig. 12 live: RST (N = 10) with an integrator, designed for the actuation delay."""
    rep = settles_on_a_run_that_holds_its_schedule(
        tmp_path,
        0.2,
        lambda where: live_servo(
            where, 500.0, 1.3, "controller.kind=rst", "controller.integrator=true"
        ),
        lambda where, rep: rep["steps"],
    )
    # the loop's nodes at real-time priority where permitted (root here), the recorder below
    logs = sorted(tmp_path.glob("run*/logs"))[-1]
    permitted = os.geteuid() == 0
    for node in ("sim", "tracker", "controller", "actuator"):
        said = (logs / f"{node}.log").read_text()
        assert ("real-time priority 10 (SCHED_FIFO)" in said) == permitted, node
        assert ("real-time priority 10 not permitted" in said) == (not permitted), node
    said = (logs / "recorder.log").read_text()  # below the loop: FIFO 1, else normal
    assert ("real-time priority 1 (SCHED_FIFO)" in said) == permitted
    assert ("real-time priority 1 not permitted" in said) == (not permitted)
    # the hops as the nodes measured them, for the whole run
    hops = rep["node_hops_ms"]
    assert set(hops) == {
        "centroid published (tracker)",
        "command published (controller)",
        "command received (actuator)",
    }
    assert 0 < hops["centroid published (tracker)"][0] < hops["command received (actuator)"][0]


def test_a_cpu_hog_beside_the_graph_leaves_the_loop_stable_and_no_stale_command_applied(
    ros_domain, tmp_path
):
    """One process spinning a core for the whole run (bounded, killed at the end): frames may
    be dropped and commands late (counted), but the loop stays stable (each step settles
    before the next, 0.5 s later: a late or dropped frame disturbs the deadbeat, which
    recovers, so the 0.1 s of a quiet machine is not the bound here) and every drive that
    reached the motor came from a command younger than max_command_age (0.1 s)."""
    hog = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import time\nend = time.monotonic() + 60\nwhile time.monotonic() < end: pass",
        ]
    )
    try:
        time.sleep(0.2)
        rep = live_servo(tmp_path, 100.0, 1.3)
    finally:
        hog.kill()
        hog.wait()
    assert not unsettled(deadbeat_steps(tmp_path / "bag"), 0.45)
    d = read_series(tmp_path / "bag", {"/actuator/applied": "velocity[0]"})
    applied = d["/actuator/applied"]
    moving = applied.value != 0.0
    age = applied.received[moving] - applied.stamp[moving]
    assert age.size > 50 and np.all(age < 0.1), np.max(age)
    assert rep["max_command"] < 1000.0  # never at the limit: the loop stayed stable


def launch_file_nodes(launch_file: Path, **args: str) -> list[tuple[str, list[str], dict]]:
    """The nodes a launch file starts with `args` over its defaults, as (executable, ROS
    arguments, environment) in the file's order: `$(var)`, `$(eval)` and `$(find-pkg-share)`
    substituted as ros2 launch does (no launch wheel here to run the file itself)."""
    import re
    import xml.etree.ElementTree as ET

    share = Path(__file__).resolve().parents[1] / "src" / "vs_bringup"
    values: dict[str, str] = {}

    def sub(text: str) -> str:
        text = text.replace("$(find-pkg-share vs_bringup)", str(share))
        text = re.sub(r"\$\(var (\w+)\)", lambda m: values[m.group(1)], text)
        return re.sub(
            r"\$\(eval '([^']*)'\)", lambda m: repr(eval(m.group(1), {}, {"max": max})), text
        )

    root = ET.parse(launch_file).getroot()
    for a in root.iter("arg"):
        name = a.attrib["name"]
        values[name] = args.get(name, sub(a.get("default", "")))
    nodes = []
    for n in root.iter("node"):
        ros = ["-r", f"__node:={n.get('name')}"]
        for p in n.iter("param"):
            if p.get("from"):
                ros += ["--params-file", sub(p.attrib["from"])]
            else:
                ros += ["-p", f"{p.get('name')}:={sub(p.attrib['value'])}"]
        env = {e.attrib["name"]: sub(e.attrib["value"]) for e in n.iter("env")}
        nodes.append((n.attrib["exec"], ros, env))
    return nodes


def test_the_sim_launch_file_at_500_frames_per_second_settles(processes, tmp_path):
    """servo_sim.launch.xml started with frame_rate:=500 as ros2 launch would start it: the
    controller and the actuator get the launch file's actuation_delay (max(1/fs, 6 ms), the
    nodes' own default too, vs_common.loop_timing), the auto controller is then the RST, and
    both steps settle within 0.2 s (with the 2 ms the nodes used to default to, the deadbeat
    chosen for it overshot 622 % and did not settle)."""
    launch_file = Path(__file__).resolve().parents[1] / "src/vs_bringup/launch/servo_sim.launch.xml"

    def run(where: Path) -> dict:
        bag = where / "bag"
        procs = []
        for exe, ros, env in launch_file_nodes(launch_file, frame_rate="500.0", bag=str(bag)):
            if exe == "sim_node":
                ros += ["-p", "duration:=1.5"]
            procs.append(processes.start(exe, *ros, log=where / f"{exe}.log", env=env))
        try:
            procs[-1].wait(timeout=60.0)
        finally:
            processes.stop_all()
        return servo_report(str(bag), band=0.05).to_json()

    rep = settles_on_a_run_that_holds_its_schedule(
        tmp_path, 0.2, run, lambda where, rep: rep["steps"]
    )
    actuator = next(v for k, v in rep["status"].items() if k.endswith("actuator"))
    assert float(actuator["actuation_delay_s"]) == 0.006
    logs = [p.read_text() for p in tmp_path.glob("run*/controller_node.log")]
    assert all("auto: rst for an actuation delay of 6 ms" in log for log in logs), logs


def test_the_launch_files_and_the_nodes_default_the_actuation_delay_alike():
    """One default (vs_common.loop_timing.default_actuation_delay) for every way of starting
    the graph: the launch files' expression gives it at each rate."""
    from vs_common.loop_timing import default_actuation_delay

    root = Path(__file__).resolve().parents[1] / "src/vs_bringup/launch"
    for launch_file in sorted(root.glob("*.launch.xml")):
        for fs in (50.0, 100.0, 166.0, 200.0, 500.0, 1000.0):
            nodes = launch_file_nodes(launch_file, frame_rate=repr(fs), bag="b")
            got = {
                exe: float(a.split(":=")[1])
                for exe, ros, _ in nodes
                for a in ros
                if a.startswith("actuation_delay:=")
            }
            want = default_actuation_delay(fs)
            assert got == {"controller_node": want, "actuator_node": want}, (launch_file, fs)


def test_calibration_on_the_live_clock_finds_km_within_a_percent(ros_domain, tmp_path):
    """`vs launch calibrate --sim` live, with the default actuation delay (10 ms at 100
    frames/s) and with 20 ms: K_M within 1 % of the sim's 1.0 and the delay measured within a
    millisecond (the fit at lag 0 alone gave 0.9488 and 0.8985 here)."""
    for delay in (None, 0.02):
        out = tmp_path / f"rig{delay}.yaml"
        argv = ["launch", "calibrate", "--sim", "--fs", "100", "--logs", str(tmp_path)]
        argv += ["--set", f"calibrate.output={out}", "--json", str(tmp_path / "cal.json")]
        if delay is not None:
            argv += ["--actuation-delay", str(delay)]
        p = subprocess.run([str(BIN / "vs"), *argv], capture_output=True, text=True, timeout=90)
        assert p.returncode == 0, p.stdout + p.stderr
        model = yaml.safe_load(out.read_text())
        assert abs(model["motor_velocity_gain"] - 1.0) < 0.01, (delay, model)
        said = re.search(r"commands take effect ([\d.]+) ms after their sample", p.stdout)
        assert said, p.stdout
        assert abs(float(said.group(1)) - 1e3 * (delay or 0.01)) < 1.0, p.stdout


def test_nodes_at_another_frame_rate_than_the_camera_refuse_to_servo(ros_domain, tmp_path):
    """The sim at 500 frames/s, the controller and the actuator left at 100 (the integrator's
    case: the loop went unstable, command at its limit, the marker lost every second). Within
    FrameRateCheck's window of 8 frames, before the first step at 0.2 s, the controller holds
    its law and the actuator latches a stop, each with the one-line reason; the motor never
    moves more than the noise before the refusal drove it (|command| < 1). `vs launch` prints
    both errors and exits 1."""
    said: list[str] = []
    rep = live_servo(tmp_path, 100.0, 1.5, "sim.frame_rate=500.0", code=1, said=said)
    why = "stamps arrive at 500 frames/s but frame_rate is 100: give every node the camera's"
    assert f"vs launch: error from controller: refusing to servo, commanding 0: {why}" in "\n".join(
        said
    )
    logs = tmp_path / "logs"
    assert f"refusing to servo, commanding 0: {why}" in (logs / "controller.log").read_text()
    actuator = (logs / "actuator.log").read_text()
    assert f"EMERGENCY STOP (frame_rate: {why}" in actuator
    assert "marker lost" not in (logs / "tracker.log").read_text()
    assert rep["max_command"] < 1.0, rep["max_command"]
    d = read_series(tmp_path / "bag", {"/actuator/applied": "velocity[0]"})
    applied = d["/actuator/applied"]
    assert np.count_nonzero(applied.value) <= 8  # the window's frames, then drive 0
