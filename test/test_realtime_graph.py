"""The loop on the live clock (separate processes, wall-clock frames, the actuator applying each
command a fixed delay after its image's instant), judged from the recorded bag: Fig. 10 and
Fig. 12 settle, and a CPU hog beside the graph neither destabilises it nor lets a stale
command reach the motor. Bounds are the physics' (settling, limits), not timing."""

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


def settled_within(rep: dict, bound: float) -> None:
    assert len(rep["steps"]) == 2, rep["steps"]
    for s in rep["steps"]:
        assert s["settling"] is not None and s["settling"] < bound, rep["steps"]


def deadbeat_settled_within(bag: Path, bound: float) -> None:
    """Settling in a 5 % band: the ramp-target deadbeat's noise gain leaves the centroid
    wiggling by about +-0.3 px (0.15 px std) after it has reached the step in 4 samples, in
    lockstep too; a 2 % band (0.2 px) is 1.3 std, and its settling time a lottery."""
    rep = servo_report(str(bag), band=0.05)
    settled_within({"steps": [st.__dict__ for st in rep.steps]}, bound)


def test_deadbeat_at_100_frames_per_second_settles_on_the_live_clock(ros_domain, tmp_path):
    """Fig. 10 live: the deadbeat designed with the camera model and the actuator's one-frame
    actuation delay settles in 4 samples (40 ms) by design; the bag must show < 0.1 s."""
    rep = live_servo(tmp_path, 100.0, 1.3)
    deadbeat_settled_within(tmp_path / "bag", 0.1)
    actuator = next(v for k, v in rep["status"].items() if k.endswith("actuator"))
    assert float(actuator["actuation_delay_s"]) == 0.01  # one frame period, designed for
    log = (tmp_path / "logs" / "controller.log").read_text()
    assert "deadbeat for an actuation delay of 10 ms" in log


def test_rst_with_integrator_at_500_frames_per_second_settles_on_the_live_clock(
    ros_domain, tmp_path
):
    """Fig. 12 live: RST (N = 10) with an integrator, designed for the actuation delay."""
    rep = live_servo(tmp_path, 500.0, 1.3, "controller.kind=rst", "controller.integrator=true")
    settled_within(rep, 0.2)
    # the loop's nodes at real-time priority where permitted (root here), the recorder below
    logs = tmp_path / "logs"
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
    deadbeat_settled_within(tmp_path / "bag", 0.45)
    d = read_series(tmp_path / "bag", {"/actuator/applied": "velocity[0]"})
    applied = d["/actuator/applied"]
    moving = applied.value != 0.0
    age = applied.received[moving] - applied.stamp[moving]
    assert age.size > 50 and np.all(age < 0.1), np.max(age)
    assert rep["max_command"] < 1000.0  # never at the limit: the loop stayed stable
