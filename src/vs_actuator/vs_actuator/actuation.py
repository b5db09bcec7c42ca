"""The actuator between its node's callbacks and its driver, ROS-free.

Each command passes the safety (vs_actuator.safety) and is scheduled (vs_actuator.timing): it
takes effect `actuation_delay` s after its stamp. A board that keeps time itself (`timed`)
receives it ahead of its instant; for the other drivers the timing thread holds it until its
instant. A command arriving after its instant is late: applied on arrival and counted. The
timing thread also checks the watchdog every frame period, at absolute deadlines: an executor
busy with other callbacks, or starved under load, does not delay it.

A stop (the topic, the service, a driver fault, a frame-rate mismatch) latches, drops every
command held and acts at once; only `reset` clears it, and nothing restarts by itself: with a
stop file (vs_actuator.stop_file) the latch outlives the process, and a restarted actuator
starts stopped.

Two locks: `lock` over the safety decisions and the schedule, `output_lock` over the driver
and the applied drive's publication, in order (a serial board answers each line, and two
threads must not read its replies at once); `lock` is taken first when both are.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from typing import Protocol

from vs_common.diagnostics import LatencyWindow
from vs_common.loop_timing import FrameRateCheck

from .drivers import Driver, DriverError, NullDriver
from .safety import ActuatorSafety, Decision, Limits
from .status import ActuatorState, actuator_state, actuator_status
from .stop_file import StopFile
from .timing import ActuationSchedule

OK_REASONS = ("ok", "clipped", "rate")  # the decisions that drive as commanded (or limited)
# the commands refused for themselves: they do not count in the stamps' rate (a stray source
# of NaN would otherwise latch a frame-rate stop; one of valid commands still does)
REFUSED = ("invalid", "stale", "future", "before_reset", "estop")


class Outputs(Protocol):
    """What the actuator sends out through its node."""

    def report(self, level: str, text: str, period: float = 1.0, key: str | None = None) -> None:
        """Log `text` at `level` at most once per `period` s for each `key` (0: every time)."""

    def publish_applied(self, decision: Decision, stamp: float) -> None:
        """The drive applied and why, stamped with its command's stamp."""

    def publish_state(self) -> None:
        """The state (`Actuation.state`), when it changed."""

    def publish_status(self) -> None:
        """The status (`Actuation.status`), now."""


class Actuation:
    """Commands, stops and resets to the driver, on the clock `clock` (s, the node's)."""

    def __init__(
        self,
        limits: Limits,
        actuation_delay: float,
        frame_rate: float,
        clock: Callable[[], float],
        out: Outputs,
        stop_file: StopFile | None = None,
        steady: Callable[[], float] | None = None,
    ) -> None:
        self.clock = clock
        # the watchdog's, the rate limit's and the encoder's time: monotonic on the live clock
        # (a step of the wall clock cannot hold the watchdog), the node's under sim time
        self.steady = steady or time.monotonic
        self.out = out
        self.stop_file = stop_file or StopFile(None)
        self.safety = ActuatorSafety(limits)
        self.schedule: ActuationSchedule[tuple[Decision, float]] = ActuationSchedule(
            actuation_delay
        )
        # gaps beyond the watchdog's window are pauses: the watchdog stops the motor then
        self.rate_check = FrameRateCheck(frame_rate, max_gap_periods=limits.watchdog_periods)
        self.arrival = LatencyWindow()  # image stamp to the command's arrival here, s
        self.apply_lag_max = 0.0  # s, the latest a held command was applied after its instant
        self.watchdog_late_max = 0.0  # s, the latest a check ran after its deadline
        self.driver: Driver = NullDriver()
        self.driver_name = "null"
        self.configured = False
        self.active = False
        self.active_since = 0.0  # s, the last activation or reset
        self.counts: dict[str, int] = {}
        self.last_reason = "idle"
        self.lock = threading.Lock()  # the safety decisions and the schedule
        self.output_lock = threading.Lock()  # the driver and the applied drive, in order
        self.stopping = threading.Event()
        self.wake = threading.Event()  # a command was scheduled
        self.timing = threading.Thread(target=self.timing_loop, name="timing", daemon=True)

    @property
    def limits(self) -> Limits:
        return self.safety.limits

    def start(self) -> None:
        """Start the timing thread."""
        self.timing.start()

    def stop_timing(self) -> None:
        """End the timing thread (waits up to 1 s)."""
        self.stopping.set()
        self.wake.set()
        self.timing.join(timeout=1.0)

    # Commands and the encoder.
    def command(self, u: float, stamp: float) -> None:
        """A command `u` stamped `stamp` (s): decided, scheduled and counted (a far-future
        one refused at once, an out-of-order one ignored); a stop when the stamps' rate of the
        commands not REFUSED is not the frame rate; late and refused commands reported."""
        with self.lock:  # the decision under the lock; publishing outside it
            now = self.clock()
            decision = self.safety.command(u, stamp, now, self.steady())
        if decision.reason == "out_of_order":  # a stray source's or a repeat of the past
            self.counts["out_of_order"] = self.counts.get("out_of_order", 0) + 1
            self.out.report(
                "warn",
                f"command stamped {stamp:.6f} s: before the last one decided"
                f" ({self.safety.last_stamp:.6f} s): ignored",
                key="refused:out_of_order",
            )
            return
        if decision.reason not in REFUSED:  # the rate of the commands it acts on
            mismatch = self.rate_check.add(stamp)
            if mismatch and not self.safety.estopped:
                self.stop("frame_rate", mismatch)
        if decision.reason in ("future", "stale"):  # its instant is far off: the zero acts
            self.apply(decision, stamp)  # now, and its stamp counts in no timing figure
            self.report_refused(u, stamp, decision)
            return
        with self.lock:
            at, late = self.schedule.instant(stamp, now)
            self.arrival.add(now - stamp)
            hold = not (late or self.driver.timed)
            if hold:
                self.schedule.push(at, (decision, stamp))
        if hold:
            self.wake.set()
        else:  # a timed board gets it ahead of its instant; a late command goes at once
            self.apply(decision, stamp, at if self.driver.timed else None)
        if late:
            self.out.report(
                "warn",
                f"command stamped {stamp:.6f} s arrived {(now - at) * 1e3:.1f} ms after its"
                f" instant (actuation_delay {self.schedule.delay * 1e3:.1f} ms): applied on"
                " arrival",
                period=5.0,
                key="late_command",
            )
        self.report_refused(u, stamp, decision)

    def report_refused(self, u: float, stamp: float, decision: Decision) -> None:
        """A refused command's line: once a second per reason (a held controller sends one
        per frame)."""
        if decision.reason not in OK_REASONS:
            self.out.report(
                "warn",
                f"command {u!r} stamped {stamp:.6f} s: {decision.reason}, drive 0",
                key=f"refused:{decision.reason}",
            )

    def encoder(self, position: float) -> None:
        """The latest encoder reading (rad or m), for the soft position limits; a non-finite
        one is refused, counted (`encoder_refused`) and reported once a second."""
        with self.lock:
            ok = self.safety.encoder(position, self.steady())
        if not ok:
            self.counts["encoder_refused"] = self.counts.get("encoder_refused", 0) + 1
            self.out.report(
                "warn",
                f"encoder reading {position!r}: not finite, refused (the last finite one counts)",
                key="refused:encoder",
            )

    def set_limits(self, limits: Limits) -> None:
        """New limits, from the next decision on."""
        with self.lock:
            self.safety.set_limits(limits)

    def apply(self, decision: Decision, stamp: float, at: float | None = None) -> None:
        """Send to the driver (to take effect at `at`, default now) and publish the drive
        applied, stamped `stamp`; one thread at a time. A driver fault latches a stop."""
        fault = False
        with self.output_lock:
            if self.safety.estopped and decision.output != 0.0:
                decision = Decision(0.0, "estop")  # decided before a stop that came since
            try:
                self.driver.apply(decision.output, self.clock() if at is None else at)
            except DriverError as exc:
                self.out.report("error", f"driver: {exc}: emergency stop latched")
                self.safety.emergency_stop("driver", str(exc))
                decision = Decision(0.0, "driver_error")
                fault = True
            self.counts[decision.reason] = self.counts.get(decision.reason, 0) + 1
            self.last_reason = decision.reason
            self.out.publish_applied(decision, stamp)
        if fault:
            self.out.publish_state()

    # The timing thread.
    def timing_loop(self) -> None:
        """Held commands at their instants, a watchdog check every frame period (a trip comes
        watchdog_periods to watchdog_periods + 1 periods after the last command)."""
        period = self.limits.frame_period
        deadline = time.monotonic() + period
        while not self.stopping.is_set():
            try:
                with self.lock:
                    due_at = self.schedule.next_due()
                wait = min(deadline - time.monotonic(), due_at - self.clock())
                if wait > 0.0:
                    self.wake.wait(wait)
                    self.wake.clear()
                    continue
                self.apply_due()
                late = time.monotonic() - deadline
                if late >= 0.0:
                    self.check_lateness(late)
                    self.tick()
                    # next check a period on; after a suspension, from now
                    deadline = max(deadline + period, time.monotonic())
            except Exception as exc:  # noqa: BLE001 - the context may be shutting down
                if not self.stopping.is_set():
                    print(f"actuator: timing thread: {exc}", flush=True)
                    self.stopping.wait(period)

    def apply_due(self) -> None:
        """Apply the held commands whose instant has come."""
        with self.lock:
            now = self.clock()
            items = self.schedule.due(now)
        for at, (decision, stamp) in items:
            self.apply_lag_max = max(self.apply_lag_max, now - at)
            self.apply(decision, stamp)

    def tick(self) -> None:
        """One watchdog check: drive zero when commands stopped for watchdog_periods frames."""
        with self.lock:
            d = self.safety.tick(self.steady())
        if d is not None:
            self.apply(d, self.clock())
            self.out.report(
                "warn",
                f"watchdog: no command for {self.limits.watchdog_periods} frame periods: drive 0",
                period=0.0,
            )

    def check_lateness(self, late: float) -> None:
        """Record how late a watchdog check ran; warn when a whole watchdog window late.

        A Python thread cannot run while another holds the interpreter lock, and rclpy holds it
        through a DDS publish that blocks (Fast DDS shared-memory port checks can take
        hundreds of ms). Such a stall delays the watchdog: it is measured and reported here,
        and the motor board's own watchdog (board_watchdog_periods) is the backstop.
        """
        self.watchdog_late_max = max(self.watchdog_late_max, late)
        if late > self.limits.watchdog_periods * self.limits.frame_period:  # a whole window
            self.out.report(
                "warn",
                f"watchdog check ran {late * 1e3:.0f} ms late: this process was held"
                " (the motor board's own watchdog is the backstop)",
                key="late",
            )

    # The emergency stop.
    def stop(self, source: str, why: str = "") -> None:
        """Latch a stop from `source` ('topic', 'service', 'frame_rate', ...): every held
        command dropped, drive 0 at once, the driver's own stop; logged and published."""
        with self.lock:
            self.schedule.clear()
            d = self.safety.stop_request(True, why) if source == "topic" else None
            self.apply(d or self.safety.emergency_stop(source, why), self.clock())
        try:
            with self.output_lock:
                self.driver.stop()
        except DriverError as exc:
            self.out.report("warn", f"driver: {exc}")
        self.out.report(
            "error",
            f"EMERGENCY STOP ({source}{': ' + why if why else ''}): drive 0 until reset",
            period=0.0,
        )
        st = self.safety.state()
        failed = self.stop_file.write(st.source, st.why)
        if failed is not None:
            self.out.report("warn", f"{failed}: a restart would not keep this stop", 0.0)
        self.out.publish_state()
        self.out.publish_status()

    def restore_stop(self) -> None:
        """At start: a stop the stop file holds (latched by an earlier process of this
        actuator, killed since) latches again, source 'restart'."""
        kept = self.stop_file.read()
        if kept is not None:
            source, why = kept
            before = f"latched by the {source} before this actuator restarted"
            self.stop("restart", before + (f" ({why})" if why else ""))

    def stop_topic(self, asserted: bool) -> None:
        """The stop topic's value: `true` latches a stop; `false` only withdraws the request
        (the latch stays)."""
        if asserted:
            if not self.safety.stop_asserted or not self.safety.estopped:
                self.stop("topic")
            return
        if self.safety.stop_asserted:
            with self.lock:
                self.safety.stop_request(False)
            self.out.report(
                "warn",
                "stop request withdrawn on the topic: the stop stays latched until a reset"
                " (service reset)"
                if self.safety.estopped
                else "stop request withdrawn",
                period=0.0,
            )
            self.out.publish_state()

    def reset(self, callers: str) -> tuple[bool, str]:
        """Clear the stop, asked by one of `callers` (the nodes that could have): (done, the
        answer). Refused while a stop request is asserted; afterwards the motor moves on the
        next fresh command."""
        failed: str | None = None
        with self.lock:
            was = self.safety.state()
            refused = self.safety.reset(self.clock())
            if refused is None:
                self.schedule.clear()
                self.active_since = self.clock()
                failed = self.stop_file.clear()
        if refused is None and failed is not None:
            self.out.report("warn", f"{failed}: a restart would latch the stop again", 0.0)
        if refused is not None:
            self.out.report("warn", f"reset refused (a client of it: {callers}): {refused}", 0.0)
            return False, refused
        self.out.report(
            "warn",
            f"RESET by a client of the reset service ({callers})"
            + (f": cleared the stop from the {was.source}" if was.latched else ": no stop latched")
            + "; the motor moves on the next fresh command",
            period=0.0,
        )
        self.out.publish_state()
        return True, "emergency stop released: the motor moves on the next fresh command"

    # The driver's lifecycle.
    def configure(
        self, name: str, make: Callable[[], Driver], unset_limits: Sequence[str]
    ) -> str | None:
        """Open the driver `name` with `make`: None, or why not (the serial driver needs its
        soft position limits: `unset_limits` names those not set)."""
        if name == "serial" and unset_limits:
            return (
                f"the serial driver needs explicit soft limits: set {unset_limits[0]} to the"
                " stage's travel (rad or m), or to -.inf/.inf for none"
            )
        try:
            self.driver = make()
        except DriverError as exc:
            return str(exc)
        self.driver_name = name
        self.configured = True
        return None

    def activate(self) -> str | None:
        """A zero drive (the link to the board works before the loop may use it), then
        active: None, or why not."""
        try:
            with self.output_lock:
                self.driver.apply(0.0, self.clock())
        except DriverError as exc:
            return f"driver: {exc}: not activated"
        self.active = True
        self.active_since = self.clock()
        return None

    def deactivate(self) -> None:
        """Inactive: every held command dropped, drive 0."""
        self.active = False
        with self.lock:
            self.schedule.clear()
        self.apply(Decision(0.0, "inactive"), self.clock())

    def close_driver(self) -> None:
        """Close the driver (zero drive where the link allows); unconfigured, on the null
        driver."""
        try:
            with self.output_lock:
                self.driver.close()
        except DriverError as exc:
            self.out.report("warn", f"driver: {exc}")
        self.driver = NullDriver()
        self.configured = False

    def fail(self) -> None:
        """A transition failed: inactive, every held command dropped, the driver closed."""
        self.active = False
        with self.lock:
            self.schedule.clear()
        self.close_driver()

    # What it reports.
    def state(self) -> ActuatorState:
        """The state of /actuator/state."""
        return actuator_state(self.safety.state(), self.active, self.configured, self.active_since)

    def status(self) -> tuple[str, str, dict[str, object]]:
        """(level, message, values) of /diagnostics."""
        level, message = actuator_status(
            self.safety.state(), self.safety.watchdog_tripped, self.active, self.last_reason
        )
        sch = self.schedule
        values: dict[str, object] = {
            **dict(sorted(self.counts.items())),
            "stamp_rate_hz": f"{self.rate_check.measured:.4g}",
            "drive": f"{self.safety.output:.6g}",
            "watchdog_late_max_s": f"{self.watchdog_late_max:.6f}",
            "actuation_delay_s": f"{sch.delay:.6f}",
            "commands_on_time": sch.on_time,
            "commands_late": sch.late,
            "commands_late_max_s": f"{sch.late_max:.6f}",
            "held_apply_lag_max_s": f"{self.apply_lag_max:.6f}",
            # image stamp to the command's arrival: the last 1000 commands
            **self.arrival.summary(),
        }
        return level, message, values

    def closing_line(self) -> str:
        """The node's last line: the decisions and how the commands kept time."""
        sch = self.schedule
        return (
            f"actuator stopped; decisions: {self.counts}; commands {sch.on_time} on"
            f" time, {sch.late} late (at most {sch.late_max * 1e3:.1f} ms,"
            f" actuation_delay {sch.delay * 1e3:.2f} ms);"
            f" watchdog checks at most {self.watchdog_late_max * 1e3:.1f} ms late"
        )
