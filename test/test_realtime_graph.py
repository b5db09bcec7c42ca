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
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from vs_analysis.bag import read_series
from vs_bringup.servo_report import servo_report

BIN = Path(sys.executable).parent


def live_servo(tmp_path: Path, fs: float, duration: float, *sets: str) -> dict:
    """`vs launch servo --sim --clock realtime` with a recording; its JSON report."""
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
    assert p.returncode == 0, p.stdout + p.stderr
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
        ("sim", ("frames_dropped", "drive_instants_missing", "drives_late")),
        ("tracker", ("images_missing",)),
        ("actuator", ("commands_late",)),
    ):
        values = next((v for k, v in rep["status"].items() if k.endswith(node)), {})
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
    assert "normal scheduling" in (logs / "recorder.log").read_text()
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
