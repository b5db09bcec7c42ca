"""Properties of the actuator's safety, whatever the limits (in the node's declared ranges) and
whatever the sequence of commands (NaN, +-Inf, huge; stamps far in the future or the past,
repeated, out of order; a clock that steps back), encoder readings (NaN, +-Inf), stop
requests, stops, resets, watchdog ticks and limit changes: every drive decided is finite,
within the command limit and the rate limit, never further out of the soft position limits;
while a stop is latched every drive is zero; a reset moves nothing by itself (the first
non-zero drive after it is a command stamped after it); the drive changes by at most one frame
period's worth of the rate limit (from zero at the start and after a reset too); no drive on a
far-future stamp; while position limits are set, none without a recent encoder reading."""

import math
from dataclasses import replace

from hypothesis import given, settings
from hypothesis import strategies as st

from vs_actuator.safety import ActuatorSafety, Decision, Limits

# bounded, reproducible, no example database in the tree
PROPERTY = settings(max_examples=200, deadline=None, derandomize=True, database=None)


def log_uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: 10.0**e)


# the actuator node's declared ranges (actuator_node.PARAMETERS, docs/parameters.md)
@st.composite
def limits(draw: st.DrawFn) -> Limits:
    bound = st.floats(-2.0, 2.0)
    low, high = draw(bound | st.none()), draw(bound | st.none())
    if low is not None and high is not None and not low < high:
        low, high = (None, None) if low == high else (min(low, high), max(low, high))
    return Limits(
        command_limit=draw(st.sampled_from([100.0, 10.0, math.inf]) | log_uniform(1e-9, 1e6)),
        rate_limit=draw(st.sampled_from([1e5, 1e3, math.inf]) | log_uniform(1e-9, 1e9)),
        position_min=-math.inf if low is None else low,
        position_max=math.inf if high is None else high,
        frame_period=1.0 / draw(st.sampled_from([100.0, 500.0]) | log_uniform(1.0, 5000.0)),
        watchdog_periods=draw(st.sampled_from([5, 1]) | st.integers(1, 10000)),
        max_command_age=draw(st.sampled_from([0.1, 1000.0]) | log_uniform(1e-6, 1000.0)),
    )


EXTREMES = [math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324]
commands = st.floats(-200.0, 200.0) | st.sampled_from(EXTREMES) | st.floats()
# the command's age at arrival, s: on time, late, stale, far past, far future (negative)
ages = (
    st.floats(0.0, 0.01)
    | st.just("repeat")  # the last command's stamp again
    | st.sampled_from([-1e9, 1e9, -1e-9])
    | st.floats(-1e9, 1e9)
)
# the clock's step before the event, s: mostly forward, sometimes back
steps = st.floats(0.0, 0.01) | st.floats(0.0, 2.0) | st.floats(-1.0, 0.0)
command = st.tuples(st.just("command"), steps, commands, ages)
encoder = st.tuples(st.just("encoder"), st.floats(-3.0, 3.0) | st.sampled_from(EXTREMES))
others = st.one_of(
    st.tuples(st.just("tick"), steps),
    st.tuples(st.just("estop"), st.sampled_from(["service", "driver", "frame_rate"])),
    st.tuples(st.just("stop_request"), st.booleans()),
    st.tuples(st.just("reset"), steps),
    st.tuples(st.just("limits"), limits()),
)
# half of the events commands, a sixth encoder readings
events = st.lists(command | (encoder | others | others), min_size=20, max_size=80)


class Oracle:
    """What the safety must guarantee, from the events alone."""

    def __init__(self, lim: Limits) -> None:
        self.limits = lim
        self.latched = False
        self.asserted = False
        self.position = math.nan  # the last finite encoder reading (none yet: NaN)
        self.position_time = -math.inf  # when it came
        self.reset_at = -math.inf
        self.drive = 0.0  # the last drive decided (what the driver has)
        self.drive_time: float | None = None  # when a command or the watchdog last decided it

    def check(self, d: Decision, now: float, stamp: float | None = None) -> None:
        lim = self.limits
        assert math.isfinite(d.output), d
        if d.reason == "out_of_order":  # ignored: the drive as it was, nothing sent
            assert d.output == self.drive, (self.drive, d)
            return
        assert abs(d.output) <= lim.command_limit, d
        if self.latched:
            assert d.output == 0.0, d
        if d.output != 0.0 and stamp is not None:  # never on a far-future stamp
            assert stamp - now <= lim.max_command_age, (stamp, now, d)
        if lim.bounded and not now - self.position_time <= lim.watchdog_periods * lim.frame_period:
            assert d.output == 0.0, (self.position_time, now, d)  # no recent reading
        p = self.position
        if p >= lim.position_max:
            assert d.output <= 0.0, (p, d)
        if p <= lim.position_min:
            assert d.output >= 0.0, (p, d)
        if d.output != 0.0:  # only a fresh command moves the motor
            assert stamp is not None and stamp > self.reset_at, (stamp, self.reset_at, d)
        # the rate limit, from the last drive a command or the watchdog decided; a drive above
        # a lowered command limit falls to it at once, as to a stop
        lowered = d.reason == "clipped" and abs(d.output) == lim.command_limit < abs(self.drive)
        since = self.drive_time
        moved = d.reason in ("ok", "clipped", "rate") and not lowered
        if moved and math.isfinite(lim.rate_limit):
            # one frame period's worth at most: from zero at the start and after a reset too
            dt = lim.frame_period if since is None else max(now - since, 0.0)
            room = lim.rate_limit * min(dt, lim.frame_period)
            change = abs(d.output - self.drive)
            assert change <= room * (1 + 1e-9) + 1e-12 * abs(self.drive), (self.drive, d)
        self.drive = d.output
        if d.reason in ("ok", "clipped", "rate", "position_limit", "watchdog"):
            self.drive_time = now


@PROPERTY
@given(limits(), events)
def test_what_reaches_the_driver_is_finite_within_the_limits_and_zero_while_stopped(lim, sequence):
    safety, oracle = ActuatorSafety(lim), Oracle(lim)
    now, stamp = 1000.0, 999.99
    for event in sequence:
        kind = event[0]
        if kind == "command":
            now += event[1]
            stamp = stamp if event[3] == "repeat" else now - event[3]
            oracle.check(safety.command(event[2], stamp, now), now, stamp)
        elif kind == "tick":
            now += event[1]
            d = safety.tick(now)
            if d is not None:
                assert d == Decision(0.0, "watchdog")
                oracle.check(d, now)
        elif kind == "encoder":
            assert safety.encoder(event[1], now) == math.isfinite(event[1])  # else refused
            if math.isfinite(event[1]):
                oracle.position, oracle.position_time = event[1], now
        elif kind == "estop":
            oracle.latched = True
            oracle.check(safety.emergency_stop(event[1], "test"), now)
        elif kind == "stop_request":
            oracle.asserted = event[1]
            oracle.latched = oracle.latched or event[1]
            d = safety.stop_request(event[1], "test")
            assert (d is None) == (not event[1])
            if d is not None:
                oracle.check(d, now)
        elif kind == "reset":
            now += event[1]
            refused = safety.reset(now)
            assert (refused is not None) == oracle.asserted  # refused while still asserted
            if refused is None:
                oracle.latched = False
                oracle.reset_at = now
                oracle.drive, oracle.drive_time = 0.0, None  # a reset moves nothing itself
                assert safety.output == 0.0
        else:
            safety.set_limits(event[1])
            oracle.limits = event[1]
        assert safety.state().latched == oracle.latched


# on-time commands in motion, with the limits changed and the encoder moving between them
motion = st.lists(
    st.tuples(
        st.floats(0.0, 0.01),  # clock step, s
        st.floats(-200.0, 200.0),  # command
        st.none() | st.floats(-2.0, 2.0),  # an encoder reading
        st.none() | st.floats(0.1, 200.0),  # a new command limit
    ),
    min_size=10,
    max_size=60,
)


@PROPERTY
@given(
    st.floats(1e2, 1e5), st.sampled_from([(-1.0, 1.0), (-math.inf, 0.5), (0.0, math.inf)]), motion
)
def test_a_limit_changed_in_motion_and_a_position_limit_reached_in_motion_act_at_once(
    rate, travel, sequence
):
    lim = Limits(
        command_limit=100.0, rate_limit=rate, position_min=travel[0], position_max=travel[1]
    )
    safety, oracle = ActuatorSafety(lim), Oracle(lim)
    now = 1000.0
    for step, u, reading, command_limit in sequence:
        now += step
        if reading is not None:
            safety.encoder(reading, now)
            oracle.position, oracle.position_time = reading, now
        if command_limit is not None:
            lim = replace(lim, command_limit=command_limit)
            safety.set_limits(lim)
            oracle.limits = lim
        oracle.check(safety.command(u, now, now), now, now)
