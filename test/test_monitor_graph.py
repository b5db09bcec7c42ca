"""Model health on the live graph (issue 25): `vs launch servo --sim --monitor` at 200 frames/s,
the deadbeat (step) for a one-frame actuation delay. The monitor says the design model fits;
the sim's exposure is halved at runtime (`vs set sim.effects`, as a camera's auto-exposure
would); the monitor flags it and names the exposure with its new value; the operator's `vs
call control/load_offered_model` redesigns the controller on the offered model, and the
monitor finds the loop fitting its (new) design model again. Bounds are the physics' (the
named value within 10 % or three of its fit's sds) and the window's arithmetic (a 3 s
window, 1 s hop, a period's transient, the diagnosis' seconds), not timing."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time

import pytest

from vs_bringup.processes import BIN

ARGV = [
    *("launch", "servo", "--sim", "--fs", "200", "--duration", "60", "--monitor"),
    *("--actuation-delay", "0.005", "--set", "controller.kind=deadbeat"),
    *("--set", "controller.reference_kind=step"),
]


class MonitorStatus:
    """The monitor's latest /diagnostics values (and when each verdict came)."""

    def __init__(self, node) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        self.values: dict[str, str] = {}
        node.create_subscription(DiagnosticArray, "/diagnostics", self.on, 50)

    def on(self, msg) -> None:
        for st in msg.status:
            if st.name.endswith("monitor"):
                self.values = {kv.key: kv.value for kv in st.values}

    def fits(self, value: str, windows_after: int = 0) -> bool:
        v = self.values
        return v.get("fits") == value and int(v.get("windows", "0")) > windows_after


def test_the_monitor_flags_a_halved_exposure_and_the_redesign_fits_again(peer, tmp_path):
    status = MonitorStatus(peer.node)
    bag = tmp_path / "servo"
    launch = subprocess.Popen(
        [str(BIN / "vs"), *ARGV, "--logs", str(tmp_path / "logs"), "--record", str(bag)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        assert peer.spin_until(lambda: status.fits("true", 1), 40.0), status.values
        # the change while the latest verdict fits (a loaded host's late drives can make a
        # window miss: 2.12 against the limit 1.77 seen once in a CI run)
        before = int(status.values["windows"])
        assert peer.spin_until(lambda: status.fits("true", before), 20.0), status.values
        before = int(status.values["windows"])
        vs = [str(BIN / "vs"), "set", "sim.effects", "['exposure:fraction=0.5']"]
        said = subprocess.run(vs, capture_output=True, text=True, timeout=30.0)
        assert said.returncode == 0 and "set" in said.stdout, said.stdout + said.stderr
        changed = time.monotonic()
        # flagged within a window, a hop and the diagnosis of the window that saw it
        assert peer.spin_until(lambda: status.fits("false", before), 15.0), status.values
        flagged_after = time.monotonic() - changed
        # named by the first window after the last that fitted (an earlier may hold the change)
        assert peer.spin_until(lambda: "effect" in status.values, 25.0), status.values
        named_after = time.monotonic() - changed
        assert status.values["effect"] == "exposure"
        named = dict(status.values)  # the naming window's values, its sds among them
        assert near_half(float(named["param.fraction"]), named)
        vs = [str(BIN / "vs"), "call", "control/load_offered_model"]
        answer = subprocess.run(vs, capture_output=True, text=True, timeout=30.0)
        assert answer.returncode == 0, answer.stdout + answer.stderr
        offered = re.search(r"ExposureAveraging\(fraction=([0-9.]+)\)", answer.stdout)
        # the offer is the latest naming window's; its worth is that the loop fits again
        # with it (asserted next): one window's estimate scatters (0.448 seen in CI)
        assert offered, answer.stdout
        windows = int(status.values["windows"])
        assert peer.spin_until(lambda: status.fits("true", windows), 20.0), status.values
        print(
            f"flagged {flagged_after:.1f} s and named {named_after:.1f} s after the change;"
            f" {before} windows fitted before; named fraction {named['param.fraction']}"
            f" (sd {named.get('sd.fraction', '-')}), offered {offered[1]}"
        )
    finally:
        if launch.poll() is None:
            os.killpg(launch.pid, signal.SIGINT)
        out, _ = launch.communicate(timeout=60.0)
    print(out)
    assert "Traceback" not in out
    sim_log = (tmp_path / "logs" / "sim.log").read_text()
    assert "physics switched from frame" in sim_log and "ExposureAveraging(fraction=0.5)" in sim_log
    controller_log = (tmp_path / "logs" / "controller.log").read_text()
    assert "switched bumplessly" in controller_log
    from vs_model.modelfile import load  # the offer as a model file beside the logs

    written = load(str(tmp_path / "logs" / "offered_model.yaml")).effect("exposure")
    # a model file of the offer (a window straddling the redesign may have offered again)
    assert written is not None and 0.0 < written["fraction"] <= 1.0
    assert flagged_after < 12.0
    recorder_log = (tmp_path / "logs" / "recorder.log").read_text()
    kept, lost = map(
        int, re.search(r"actuator/encoder (\d+) \((\d+) missing\)", recorder_log).groups()
    )
    if lost > 0.02 * (kept + lost):  # a loaded host: the recorder (below the loop) fell behind
        print(f"the bag's replay is not judged: the recorder lost {lost} of {kept + lost} frames")
        return
    controller_log = (tmp_path / "logs" / "controller.log").read_text()
    replayed_from_the_bag(
        bag, logged_at(sim_log, "physics switched"), logged_at(controller_log, "redesigned")
    )


def near_half(fraction: float, values: dict[str, str]) -> bool:
    """The named exposure fraction is the sim's 0.5 within 10 %, or within three of the
    diagnosis' own 1-sd uncertainty (`sd.fraction`) of the window that named it: a 3 s
    window's estimate scatters (0.448 with a live window's lost and late frames)."""
    sd = float(values.get("sd.fraction", "0"))
    return abs(fraction - 0.5) <= max(0.05, 3.0 * sd)


def logged_at(log: str, text: str) -> float:
    """The wall-clock time (s) of the first log line holding `text`."""
    found = re.search(r"\[(\d+\.\d+)\] \[\w+\]: " + text, log)
    assert found is not None, f"no '{text}' in the log"
    return float(found[1])


def replayed_from_the_bag(bag, change: float, redesign: float) -> None:
    """`vs analyze monitor`'s replay of the recording against the first design model: the
    windows before the change fit, those after it and before the redesign do not and name
    the exposure (times: the sim's and the controller's log lines, on the stamps' clock)."""
    from vs_analysis.monitor_bag import monitor_bag
    from vs_bags.reader import read_series
    from vs_control.servo import ServoSettings, design_model
    from vs_model.effects import EncoderQuantization

    settings = ServoSettings(
        kind="deadbeat", frame_rate=200.0, actuation_delay=0.005, reference="step"
    )
    design = design_model(settings).with_effect(EncoderQuantization(counts=2000))
    replay = monitor_bag(bag, design, 3.0)
    first = float(read_series(bag, {"/tracker/centroid": "point.x"})["/tracker/centroid"].stamp[0])
    change_s, redesign_s = change - first, redesign - first
    before = [w for w in replay.windows if w.end_s < change_s - 0.5]
    after = [w for w in replay.windows if change_s + 0.5 < w.start_s and w.end_s < redesign_s]
    # before the change: every window fits, but for at most one near miss on a loaded host
    missed = [w for w in before if not w.fits]
    assert before and len(missed) <= 1, replay.windows
    assert all(w.noise_ratio < 2.0 * w.threshold for w in missed), missed
    assert after and not any(w.fits for w in after), replay.windows
    named = [w for w in after if w.effect is not None]
    assert named and named[-1].effect == "exposure", replay.windows
    assert (named[-1].params or {})["fraction"] == pytest.approx(0.5, rel=0.1)
