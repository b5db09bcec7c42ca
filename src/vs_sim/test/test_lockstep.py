"""Lockstep without ROS: frame 0's start, which drive steps the sim, a waiting frame resent
and then advanced without its drive."""

from __future__ import annotations

from vs_sim.lockstep import (
    ADVANCE,
    IGNORE,
    LOCKSTEP_SETTLE,
    OPEN_LOOP,
    RESEND,
    RESEND_AFTER,
    STEP,
    STOP,
    WAIT,
    Lockstep,
    LockstepClock,
)
from vs_sim.run import CONNECT_SETTLE


def test_frame_0_comes_once_the_whole_loop_settled():
    ls = Lockstep(created=0.0, start_timeout=10.0, timeout=0.5)
    assert ls.start(1.0, inputs=False, source=True) == WAIT
    assert ls.start(2.0, inputs=True, source=True) == WAIT
    assert ls.start(2.0 + LOCKSTEP_SETTLE + 0.01, inputs=True, source=True) == STEP


def test_without_a_command_source_it_runs_open_loop():
    ls = Lockstep(created=0.0, start_timeout=10.0, timeout=0.5)
    assert ls.start(1.0, inputs=True, source=False) == WAIT
    assert ls.start(1.0 + CONNECT_SETTLE + 0.01, inputs=True, source=False) == OPEN_LOOP
    late = Lockstep(created=0.0, start_timeout=10.0, timeout=0.5)
    assert late.start(10.1, inputs=False, source=False) == OPEN_LOOP  # the start timeout
    assert late.start(10.2, inputs=False, source=True) == STEP


def test_the_first_drive_at_or_after_the_frame_steps_repeats_are_ignored_stops_applied():
    ls = Lockstep(created=0.0, start_timeout=10.0, timeout=0.5)
    assert ls.drive(0.0, 1.0, t_k=0.01) == IGNORE  # for an earlier frame
    assert ls.drive(0.01, 1.0, t_k=0.01) == STEP
    assert ls.drive(0.01, 1.0, t_k=0.01) == IGNORE  # a repeat
    assert ls.drive(0.01, 0.0, t_k=0.01) == STOP  # a stop: applied, no step
    assert ls.drive(0.02, 1.0, t_k=0.02) == STEP


def test_a_waiting_frame_is_resent_then_advanced_without_its_drive():
    ls = Lockstep(created=0.0, start_timeout=10.0, timeout=0.5)
    ls.sent(100.0)
    assert ls.waiting(100.1, resendable=True) == WAIT
    assert ls.waiting(100.0 + RESEND_AFTER + 0.01, resendable=True) == RESEND
    assert ls.waiting(100.0 + RESEND_AFTER + 0.02, resendable=True) == WAIT  # once per 0.2 s
    assert ls.waiting(100.0 + 2 * RESEND_AFTER + 0.01, resendable=False) == WAIT
    assert ls.waiting(100.51, resendable=True) == ADVANCE
    ls.sent(101.0)
    assert ls.resends == 0 and ls.waiting(101.1, resendable=True) == WAIT


class FakeSim:
    """The node's side of the lockstep clock: what it publishes, logs and ends with."""

    def __init__(self, source: bool = True) -> None:
        self.finished = False
        self.source = source
        self.frames: list[int] = []
        self.resent: list[int] = []
        self.logs: list[tuple[str, str]] = []
        self.timers: list[object] = []
        self.closing = ""

    def publish_frame(self, frame) -> None:
        self.frames.append(frame.index)

    def publish_loop(self, frame) -> object:
        self.resent.append(frame.index)
        return None

    def end(self, line: str) -> None:
        self.closing, self.finished = line, True

    def inputs_connected(self) -> bool:
        return True

    def has_source(self) -> bool:
        return self.source

    def report(self, level: str, text: str, period: float = 1.0, key: str | None = None) -> None:
        self.logs.append((level, text))

    def create_timer(self, period, callback, /):
        self.timers.append(callback)
        return callback

    def destroy_timer(self, timer, /) -> object:
        self.timers.remove(timer)
        return True


def clock(sim: FakeSim, duration: float = 0.05, timeout: float = 0.5):
    from vs_model.modelfile import builtin
    from vs_sim.render import SensorConfig
    from vs_sim.rig import SimRig
    from vs_sim.run import SimRun

    model = builtin("paper", 100.0)
    rig = SimRig(model, SensorConfig(width=32, height=32))
    run = SimRun(model.period, duration, lockstep=True)
    ls = LockstepClock(rig, run, sim, start_timeout=10.0, timeout=timeout)
    ls.state.connected_at = -1e9  # the loop connected long ago: frame 0 at the first tick
    return ls, rig, run


def frames_published(ls, sim):
    ls.run.frames = len(sim.frames)


def test_each_drive_steps_one_frame_and_the_run_ends_after_the_last_frames_drive():
    sim = FakeSim()
    ls, rig, run = clock(sim, duration=0.03)
    ls.tick()
    assert sim.frames == [0]
    for k in range(3):
        ls.drive(1.0, stamp=k * 0.01, lag=0.0)
        ls.drive(1.0, stamp=k * 0.01, lag=0.0)  # a repeat: ignored
    assert sim.frames == [0, 1, 2, 3] and run.drives == 3
    assert any("ignoring a drive for an earlier frame" in t for _, t in sim.logs)
    assert not sim.finished
    ls.drive(1.0, stamp=0.03, lag=0.0)  # the last frame's drive: the run is complete
    assert sim.finished and sim.closing.startswith("run complete at frame 3 (duration)")


def test_a_frame_without_its_drive_is_resent_then_advanced_without_it():
    sim = FakeSim()
    ls, rig, run = clock(sim, timeout=0.5)
    ls.tick()
    frames_published(ls, sim)
    ls.state.waiting_since -= RESEND_AFTER + 0.01
    ls.tick()
    assert sim.resent == [0] and "frame 0 resent" in sim.logs[-1][1]
    ls.state.waiting_since -= 1.0
    ls.tick()
    assert sim.frames == [0, 1] and run.late_frames == 1
    assert "advancing without it" in sim.logs[-1][1]


def test_open_loop_until_a_source_appears_then_each_frame_waits_for_its_drive():
    sim = FakeSim(source=False)
    ls, rig, run = clock(sim, duration=100.0)
    ls.state.connected_at = None
    ls.state.created -= 11.0  # the start timeout passed with no command source
    ls.tick()
    assert len(sim.timers) == 1 and "running open loop at full speed" in sim.logs[-1][1]
    sim.timers[0]()  # one burst
    burst = len(sim.frames)
    assert burst > 1 and run.open_loop_frames == burst
    ls.drive(1.0, stamp=rig.k * 0.01, lag=0.0)  # a source, before the graph shows it
    assert sim.timers == [] and "each frame waits for its drive" in sim.logs[-1][1]
    assert len(sim.frames) == burst + 1  # its drive stepped the sim
