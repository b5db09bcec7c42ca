"""The actuator's state and status as plain data."""

from vs_actuator.safety import StopState
from vs_actuator.status import actuator_state, actuator_status

CLEAR = StopState(False, "", "", False)


def test_a_latched_stop_is_the_state_whatever_the_lifecycle():
    st = actuator_state(StopState(True, "topic", "pendant", True), active=True, configured=True)
    assert (st.state, st.level, st.message) == (
        "stopped",
        "error",
        "stopped: emergency stop from the topic: pendant",
    )
    assert st.values() == {
        "state": "stopped",
        "source": "topic",
        "stop_asserted": "true",
        "active_since": "0.000000",
    }


def test_active_inactive_and_unconfigured():
    assert actuator_state(CLEAR, True, True).message == "active: driving"
    assert actuator_state(CLEAR, False, True).message == "inactive: configured, not active"
    st = actuator_state(CLEAR, False, False)
    assert (st.level, st.why, st.values()["stop_asserted"]) == ("warn", "unconfigured", "false")


def test_the_status_names_the_stop_then_the_watchdog_then_inactivity():
    stop = StopState(True, "service", "", False)
    assert actuator_status(stop, True, False, "ok") == ("error", "emergency stop (service)")
    assert actuator_status(CLEAR, True, True, "ok") == ("warn", "watchdog: no commands")
    assert actuator_status(CLEAR, False, False, "ok") == ("warn", "inactive")
    assert actuator_status(CLEAR, False, True, "clipped") == ("ok", "clipped")


def test_a_new_activation_is_a_new_state():
    """A restarted actuator's state differs from the one a controller knew, though both are
    'active': the controller restarts its law on it."""
    first = actuator_state(CLEAR, True, True, since=10.0)
    again = actuator_state(CLEAR, True, True, since=12.5)
    assert first.state == again.state == "active" and first != again
    assert again.values()["active_since"] == "12.500000"
