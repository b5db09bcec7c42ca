"""Properties of the control law the controller node runs each frame (VisualServo): whatever
the configuration (each kind, parameters in their declared ranges) and whatever the sequence
of centroids, references, missed frames and holds, the command is finite and within the
command limit; a non-finite centroid, no reference or a command that overflowed gives the safe
output, status 'lost'; a hold gives the safe output, status 'held'; a non-finite reference is
refused (ModelError)."""

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vs_control.servo import KINDS, ServoOutput, ServoSettings, VisualServo, build_controller
from vs_model.errors import ModelError

# bounded, reproducible, no example database in the tree
PROPERTY = settings(
    max_examples=200,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)


def log_uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: 10.0**e)


# the controller node's declared ranges (controller_node.PARAMETERS, docs/parameters.md); the
# actuation delay up to 20 frame periods (the design's size grows with it, its law does not)
@st.composite
def servo_settings(draw: st.DrawFn) -> ServoSettings:
    frame_rate = draw(log_uniform(1.0, 5000.0))
    frames = draw(st.sampled_from([0.0, 1.0, 3.0]) | st.floats(0.0, 20.0))
    return ServoSettings(
        kind=draw(st.sampled_from(KINDS)),
        frame_rate=frame_rate,
        motor_velocity_gain=draw(log_uniform(1e-9, 1e9)),
        interaction_gain=draw(log_uniform(1e-9, 1e9)),
        reference=draw(st.sampled_from(["step", "ramp"])),
        natural_period=draw(log_uniform(0.1, 1e4)),
        integrator=draw(st.booleans()),
        threshold=draw(st.just(0.0) | st.floats(0.0, 1e6)),
        p_gain=draw(log_uniform(1e-6, 2.0)),
        actuation_delay=min(frames / frame_rate, 1.0),
    )


limits = st.just(math.inf) | st.sampled_from([1e-9, 100.0]) | log_uniform(1e-9, 1e12)
# centroids: pixels, far beyond any image (up to the largest float), NaN, +-Inf
EXTREMES = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e300, -1.5e308]
measurements = (
    st.floats(-1e4, 1e4)
    | st.sampled_from(EXTREMES)
    | st.floats(allow_nan=True, allow_infinity=True)
)
references = st.floats(allow_nan=False, allow_infinity=False) | st.floats(-1e4, 1e4)
# no configuration in the declared ranges overflows on a centroid or a reference below this
# (controller gains up to about 1e22 at the smallest loop gain, 1e-9 * 1e-9 / 5000 frames/s)
HUGE = 1e100
events = st.lists(
    st.one_of(
        st.tuples(st.just("update"), measurements, st.integers(0, 12)),
        st.tuples(st.just("reference"), references | st.sampled_from([math.nan, -math.inf])),
        st.tuples(st.just("hold")),
    ),
    max_size=60,
)


def make_servo(s: ServoSettings, limit: float) -> VisualServo | None:
    """The servo the node would run, or None where the node refuses to start (ModelError)."""
    try:
        return VisualServo(build_controller(s), s.threshold, limit=limit)
    except ModelError:
        return None


@PROPERTY
@given(servo_settings(), limits, st.none() | references, events)
def test_the_command_is_finite_and_within_the_limit_whatever_the_input(
    s, limit, reference, sequence
):
    servo = make_servo(s, limit)
    if servo is None:
        return  # a configuration the node refuses at start-up (StartupError): no command
    has_reference = reference is not None
    if reference is not None:
        servo.set_reference(reference)
    huge = has_reference and abs(reference) >= HUGE
    for event in sequence:
        if event[0] == "reference":
            huge = huge or abs(event[1]) >= HUGE
            if math.isfinite(event[1]):
                servo.set_reference(event[1])
                has_reference = True
            else:
                with pytest.raises(ModelError, match="finite"):
                    servo.set_reference(event[1])
            continue
        if event[0] == "hold":
            out = servo.hold()
            assert (out.command, out.status) == (0.0, "held")
            continue
        _, y, missed = event
        huge = huge or abs(y) >= HUGE
        out = servo.update(y, missed)
        assert math.isfinite(out.command), (y, missed, out)
        assert abs(out.command) <= limit
        if not (math.isfinite(y) and has_reference):
            assert (out.command, out.status) == (0.0, "lost")
        elif out.status == "lost":  # the law overflowed: only after a centroid far out
            assert out.command == 0.0 and huge
        else:
            assert out.status in ("ok", "recovered")


@PROPERTY
@given(servo_settings(), limits, st.floats(-1e4, 1e4), st.lists(measurements, max_size=40))
def test_a_non_finite_centroid_gives_the_safe_output_and_the_law_restarts_from_rest(
    s, limit, reference, sequence
):
    """Each non-finite centroid: zero, 'lost'; the first finite one after it: 'recovered', the
    law restarted bumplessly (a centroid at the reference then commands what a fresh servo
    commands: nothing of the lost stretch remains)."""
    servo = make_servo(s, limit)
    if servo is None:
        return
    servo.set_reference(reference)
    lost = huge = False
    for y in [*sequence, math.nan, reference]:
        huge = huge or abs(y) >= HUGE
        out = servo.update(y)
        if not math.isfinite(y) or (huge and out.status == "lost"):  # lost, or overflowed
            assert (out.command, out.status) == (0.0, "lost")
            lost = True
            continue
        assert math.isfinite(out.command) and abs(out.command) <= limit, (y, out)
        assert out.status == ("recovered" if lost else "ok")
        if lost:
            fresh = make_servo(s, limit)
            assert fresh is not None
            fresh.set_reference(reference)
            assert out.command == fresh.update(y).command
        lost = False


def test_a_centroid_whose_command_overflows_gives_the_safe_output():
    """Found by the property above: with no command limit a deadbeat's command for a centroid
    of 1e308 px was -inf, and every command after it NaN (the law's histories held it)."""
    s = ServoSettings(kind="deadbeat", frame_rate=10.0, interaction_gain=1.0, reference="step")
    servo = VisualServo(build_controller(s), limit=math.inf)
    servo.set_reference(0.0)
    assert servo.update(1e308) == ServoOutput(0.0, "lost")
    assert servo.update(-1e308) == ServoOutput(0.0, "lost")
    fresh = VisualServo(build_controller(s), limit=math.inf)
    fresh.set_reference(0.0)
    assert servo.update(2.0) == ServoOutput(fresh.update(2.0).command, "recovered")
