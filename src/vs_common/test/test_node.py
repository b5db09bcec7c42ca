"""vs_common: QoS by name, stamps, guarded callbacks."""

import math

import pytest

from vs_common.callbacks import GuardedCallbacks
from vs_common.qos import profile
from vs_common.stamps import from_stamp, to_stamp


def test_stamps_round_trip():
    for t in (0.0, 1.5, 1797294900.123456789):
        assert from_stamp(to_stamp(t)) == pytest.approx(t, abs=1e-9 * max(1.0, t) + 1e-9)


def test_unknown_qos_profile():
    with pytest.raises(ValueError, match="choices: sensor_data"):
        profile("fastest")


class _Logger:
    def __init__(self):
        self.lines = []

    def error(self, text):
        self.lines.append(text)


class _Probe(GuardedCallbacks):
    def __init__(self):
        self.logger = _Logger()

    def get_logger(self):
        return self.logger


def test_a_failing_callback_is_logged_once_per_second_and_returns():
    probe = _Probe()
    guarded = probe._guard(lambda msg: 1 / 0, "callback on /x")
    assert guarded(object()) is None and guarded(object()) is None
    assert probe.logger.lines == ["callback on /x failed: ZeroDivisionError: division by zero"]
    service = probe._guard(lambda req, resp: math.sqrt(-1), "service /s", service=True)
    response = object()
    assert service(object(), response) is response


def test_timers_that_measure_wall_durations_run_on_the_steady_clock_unless_on_sim_time():
    """A step of the wall clock (the ROS clock on the live graph) holds a timer on it for the
    step; on the steady clock it cannot. Under use_sim_time they follow sim time."""
    import rclpy
    from rclpy.clock import ClockType
    from rclpy.parameter import Parameter

    from vs_common.node import timer_clock

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        live = rclpy.create_node("live", context=context)
        sim = rclpy.create_node(
            "sim",
            context=context,
            parameter_overrides=[Parameter("use_sim_time", value=True)],
        )
        assert timer_clock(live).clock_type == ClockType.STEADY_TIME
        assert timer_clock(sim).clock_type == ClockType.ROS_TIME
        live.destroy_node()
        sim.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
