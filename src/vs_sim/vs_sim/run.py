"""A simulated run's bookkeeping, ROS-free: which frames the live clock makes (a frame whose
instant passed by more than `frame_deadline` periods is dropped and counted), the drives'
accounting (late ones, the instants that got one, the frame the loop closed at), where the run
ends (after `duration` s of frames, or with the last frame an experiment announced), and the
figures of its status and its closing line.

Times: on the live clock (realtime) stamps are wall-clock seconds and frame k's instant is
start + k T, kept on the monotonic clock (a step of the wall clock moves `start`, the stamps
follow it, the schedule does not); in lockstep they are sim seconds and frame k's instant is
k T.
"""

from __future__ import annotations

import math

from vs_common.diagnostics import GridSlots

EPS = 1e-9  # s: stamps this close are the same instant
# wall s from the graph looking connected to frame 0 (realtime), or from the rest connected to
# frame 0 open loop while no command source is on the graph (lockstep)
CONNECT_SETTLE = 1.0
# s: the furthest ahead a drive may be stamped (vs launch's largest actuation delay)
DRIVE_AHEAD_MAX = 1.0
# s: a move of the wall clock beyond this is a step (counted `clock_steps`, reported)
CLOCK_STEP = 0.1
# the live clock cannot keep its schedule (the host is overloaded) when more than this fraction
# of the frame instants is dropped, or of the drives late, over at least OVERLOAD_MIN_INSTANTS
# (the bench: 0 to 0.4 % of the instants without a drive at 500 frames/s on this 2-core host)
OVERLOAD_FRACTION = 0.02
OVERLOAD_MIN_INSTANTS = 100


class SimRun:
    """The counters of one run and the decisions made from them."""

    def __init__(
        self,
        period: float,
        duration: float,
        lockstep: bool,
        start_timeout: float = 10.0,
        frame_deadline: float = 1.0,
        board_periods: int = 0,
    ) -> None:
        self.period = period  # s, the frame period
        self.duration = duration  # s of frames (0: no end)
        self.lockstep = lockstep
        self.start_timeout = start_timeout  # realtime: s of frames to wait for the first drive
        self.frame_deadline = frame_deadline  # realtime: periods late before a frame is dropped
        self.board_periods = board_periods  # the board watchdog's window, frame periods
        self.start = 0.0  # realtime: frame 0's wall-clock instant, s
        self.running = False  # realtime: frame 0 made (the start instant is known)
        self.frames = 0  # published
        self.late_frames = 0  # lockstep: frames produced without their command
        self.dropped = 0  # realtime: frames whose instant the sim could not make
        self.open_loop_frames = 0  # lockstep: frames made with no command source
        self.drives = 0  # drives received after frame 0 (stops included)
        # the frame instants that got a drive, each once (stops off the grid apart)
        self.drive_slots = GridSlots(period)
        self.late_drives = 0  # of those, arrived after their instant (applied on arrival)
        self.late_drive_max = 0.0  # s
        self.expect_drives = False  # realtime: a command source was on the graph at frame 0
        self.closed_k: int | None = None  # realtime: the frame the first drive arrived for
        self.last_frame_stamp: float | None = None  # announced on vs/last_frame
        self.board_stops = 0  # the board watchdog's stops reported so far
        self.drives_refused = 0  # drive messages without a finite velocity, or far ahead
        self.clock_steps = 0  # realtime: steps of the wall clock the frames' stamps followed
        self._window = (0, 0, 0, 0)  # frames, dropped, drives, late at the last judgement
        self.overloaded: str | None = None  # why the host is overloaded, at the last one
        self.overloaded_windows = 0  # judgements that found it overloaded, over the run

    # The live clock.
    def follow_wall(self, wall: float, elapsed: float) -> float:
        """The wall clock reads `wall` (s) `elapsed` monotonic s after frame 0: when it has
        moved from the frames' base by more than half a frame (a step, or NTP's slew summed
        up), the base follows it, as a camera stamping with the system clock would; returns
        the shift (0: none). The frames keep their monotonic schedule."""
        shift = wall - (self.start + elapsed)
        if abs(shift) <= 0.5 * self.period:
            return 0.0
        self.start += shift
        if abs(shift) > CLOCK_STEP:
            self.clock_steps += 1
        return shift

    def begin(self, start: float, expect_drives: bool) -> None:
        """Frame 0 at wall-clock `start` (s); `expect_drives`: a command source is on the
        graph, so `duration` counts from the loop closing."""
        self.start = start
        self.expect_drives = expect_drives
        self.running = True

    def skip_to(self, k: int, elapsed: float) -> int:
        """The frame to make when frame k is due and `elapsed` s have passed since frame 0: k,
        or, when its instant passed by more than the deadline, the first whose instant is yet
        to come (k and every instant already past dropped, counted)."""
        if elapsed - k * self.period <= self.frame_deadline * self.period:
            return k
        to = max(k + 1, math.floor(elapsed / self.period) + 1)
        self.dropped += to - k
        return to

    def realtime_drive(self, stamp: float, now: float, k: int) -> float | None:
        """A drive stamped `stamp` (wall s) arriving at wall `now` (s) while frame k is the
        latest: counted; the instant it takes effect, s from frame 0 (its stamp, or on arrival
        when later: late), or None for one stamped more than DRIVE_AHEAD_MAX ahead (refused,
        counted: a board would otherwise hold it that long). The first closes the loop."""
        now -= self.start
        at = stamp - self.start
        if at - now > DRIVE_AHEAD_MAX:
            self.drives_refused += 1
            return None
        self.drives += 1
        self.drive_slots.add(stamp)
        if self.closed_k is None:  # the drive for the frame just produced
            self.closed_k = k
        if at < now:  # late (stops too: they are stamped when decided)
            self.late_drives += 1
            self.late_drive_max = max(self.late_drive_max, now - at)
            at = now
        return at

    def gave_up_waiting(self, k: int) -> bool:
        """True once, when `start_timeout` s of frames (k made) passed with no drive: the
        duration counts from frame 0 after all."""
        if self.expect_drives and self.closed_k is None and k * self.period > self.start_timeout:
            self.expect_drives = False
            return True
        return False

    def clock_done(self, k: int) -> bool:
        """The live clock has made its last frame (k frames made, 0 to k - 1)."""
        origin = self.duration_origin()
        if origin is not None and (k - origin) * self.period > self.duration + EPS:
            return True
        last = self.last_frame()
        return last is not None and k > last

    # The end of the run.
    def last_frame(self) -> int | None:
        """The index of the frame announced on vs/last_frame (None: none, or the live frame
        clock not started)."""
        if self.last_frame_stamp is None:
            return None
        if not self.lockstep:
            if not self.running:
                return None
            return round((self.last_frame_stamp - self.start) / self.period)
        return round(self.last_frame_stamp / self.period)

    def duration_origin(self) -> int | None:
        """The frame `duration` counts from: 0, or on the live clock with a command source the
        frame the loop closed at; None while that is awaited or without a duration."""
        if self.duration <= 0.0:
            return None
        if self.lockstep or not self.expect_drives:
            return 0
        return self.closed_k

    def duration_reached(self, k: int) -> bool:
        """The run's last frame has been produced (k the latest): that of `duration`, or the
        one announced on vs/last_frame."""
        last = self.last_frame()
        if last is not None and k >= last:
            return True
        origin = self.duration_origin()
        return origin is not None and ((k - origin) * self.period >= self.duration - 1e-12)

    def board_stop(self, stops: int, last_stop: tuple[float, float] | None) -> str | None:
        """The line for a new stop of the simulated board's own watchdog (`stops` so far,
        the last (last command, stop) in s from frame 0), or None when there is none new."""
        if stops == self.board_stops or last_stop is None:
            return None
        self.board_stops = stops
        origin = 0.0 if self.lockstep else self.start
        last, stop = (origin + t for t in last_stop)
        return (
            f"motor board watchdog: no drive command for {self.board_periods} frame"
            f" periods: drive 0 from {stop:.6f} s (last command at {last:.6f} s)"
        )

    # What it reports.
    def values(self) -> dict[str, object]:
        """The timing figures of /diagnostics and the closing line."""
        return {
            "frames": self.frames,
            "frames_dropped": self.dropped,
            "frames_before_loop_closed": self.closed_k or 0,
            "frames_without_command": self.late_frames,
            "frames_open_loop": self.open_loop_frames if self.lockstep else 0,
            "drives": self.drives,
            # from the first drive's instant to the last: how many got one, how many none
            "drive_instants": self.drive_slots.span,
            "drive_instants_missing": self.drive_slots.holes,
            "drives_late": self.late_drives,
            "drives_late_max_ms": f"{self.late_drive_max * 1e3:.3f}",
            "board_watchdog_stops": self.board_stops,
            "drives_refused": self.drives_refused,
            "clock_steps": self.clock_steps,
        }

    def overload(self) -> str | None:
        """Why the host is overloaded, judged over the instants since the last judgement once
        there are OVERLOAD_MIN_INSTANTS of them (the verdict holds until the next): more than
        OVERLOAD_FRACTION of the frame instants dropped, or of the drives late; None when
        not (lockstep never: it waits for the computation)."""
        now = (self.frames, self.dropped, self.drives, self.late_drives)
        frames, dropped, drives, late = (a - b for a, b in zip(now, self._window, strict=True))
        instants = frames + dropped
        if self.lockstep or instants < OVERLOAD_MIN_INSTANTS:
            return self.overloaded
        self._window = now
        why = []
        if dropped > OVERLOAD_FRACTION * instants:
            why.append(f"{dropped / instants:.1%} of {instants} frame instants dropped")
        if drives and late > OVERLOAD_FRACTION * drives:
            why.append(f"{late / drives:.1%} of {drives} drives late")
        self.overloaded = " and ".join(why) or None
        self.overloaded_windows += self.overloaded is not None
        return self.overloaded

    def status(self) -> tuple[str, str, dict[str, object]]:
        """(level, message, values) of /diagnostics: a warning with the cause "host
        overloaded" while the live clock cannot keep its schedule (`overload`)."""
        values = self.values()
        why = self.overload()
        values["host_overloaded"] = "true" if why else "false"
        values["overloaded_windows"] = self.overloaded_windows
        if why:
            return "warn", f"host overloaded: {why}", values
        if self.dropped or self.late_frames or self.late_drives:
            return "warn", "frames dropped or drives late", values
        return "ok", "on schedule", values

    def end_line(self, k: int) -> str:
        """The closing line, the run complete at frame k."""
        v = self.values()
        last = self.last_frame()
        why = "the announced last frame" if last is not None and k >= last else "duration"
        return (
            f"run complete at frame {k} ({why}): {v['frames']} frames published,"
            f" {v['frames_dropped']} dropped (instant missed),"
            f" {v['frames_without_command']} without their command (lockstep),"
            f" {v['frames_open_loop']} open loop (lockstep, no command source),"
            f" {v['drives_late']} drives late (at most {v['drives_late_max_ms']} ms),"
            f" {v['board_watchdog_stops']} board watchdog stops"
        )
