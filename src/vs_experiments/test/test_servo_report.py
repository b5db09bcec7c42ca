"""The servo report's figures taken from the nodes' /diagnostics (no bag needed)."""

import pytest

from vs_experiments.servo_report import ServoReport, StepResult


def report(status: dict) -> ServoReport:
    return ServoReport([], 0.0, None, 0, status=status)


def test_the_hops_as_the_nodes_measured_them_for_the_whole_run():
    rep = report(
        {
            "/left/tracker": {
                "latency_run_p50_ms": "1.010",
                "latency_run_p99_ms": "2.500",
                "latency_max_ever_ms": "9.000",
            },
            "/left/actuator": {
                "latency_run_p50_ms": "1.600",
                "latency_run_p99_ms": "2.400",
                "latency_max_ever_ms": "7.5",
            },
            "/left/controller": {"latency_p50_ms": "1.2"},  # an older node: no run figures
        }
    )
    assert rep.node_hops_ms() == {
        "centroid published (tracker)": (1.01, 2.5, 9.0),
        "command received (actuator)": (1.6, 2.4, 7.5),
    }
    text = rep.text()
    assert "at the nodes" in text and "command received (actuator)" in text
    assert "command published (controller)" not in text
    assert rep.to_json()["node_hops_ms"]["command received (actuator)"] == [1.6, 2.4, 7.5]


def test_no_diagnostics_no_node_hops():
    assert report({}).node_hops_ms() == {} and "at the nodes" not in report({}).text()


def test_the_shares_count_each_frame_instant_once_from_the_first_drive_to_the_last():
    """4000 instants from the first drive's to the last's, 8 without a drive, 4 late: 0.2 %
    without a drive and 0.3 % without one in time; the frames and drives received (the
    start-up's included) do not enter. A sim without the counts: frames and drives."""
    sim = {
        "frames": "4004",
        "frames_dropped": "2",
        "frames_before_loop_closed": "3",
        "drives": "4007",
        "drive_instants": "4000",
        "drive_instants_missing": "8",
        "drives_late": "4",
    }
    shares = report({"/sim": sim}).command_shares()
    assert shares["instants"] == 4000
    assert shares["without_command_percent"] == pytest.approx(0.2)
    assert shares["without_on_time_command_percent"] == pytest.approx(0.3)
    old = {k: v for k, v in sim.items() if not k.startswith("drive_instants")}
    old["drives"] = "3983"
    shares = report({"/sim": old}).command_shares()
    assert shares["instants"] == 4003
    assert shares["without_command_percent"] == pytest.approx(100 * 20 / 4003)
    assert report({"/tracker": {}}).command_shares() == {}  # a rig: no simulated board


def test_a_step_that_does_not_settle_reads_so():
    """The unstable loop's steps (Fig. 11) read 'does not settle', not 'settles in did not
    settle'; a settled one its time in ms."""
    assert StepResult(0.2, 10.0, None, 401.0).settles() == "does not settle"
    assert StepResult(0.2, 10.0, 0.124, 4.0).settles() == "settles in 124 ms"


def test_a_step_is_named_by_the_reference_before_and_after_it():
    """For the figure titles: 'step 2: 137.5 -> 127.5 px, settles in 30 ms'; without the level
    (a report built without it), the size."""
    assert StepResult(0.7, -10.0, 0.03, 4.0, 127.5).named(2) == (
        "step 2: 137.5 -> 127.5 px, settles in 30 ms"
    )
    assert StepResult(0.2, 10.0, None, 401.0, 10.0).named(1) == (
        "step 1: 0 -> 10 px, does not settle"
    )
    assert StepResult(0.2, 10.0, 0.124, 4.0).named(1) == "step 1: +10 px, settles in 124 ms"
