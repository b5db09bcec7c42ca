"""Graph specs: which nodes, with which parameters and environment."""

import json

import pytest

from vs_bringup.launch import CONTAINER, build_graph, compose, composed_names
from vs_bringup.processes import node_environment
from vs_common.scheduling import LOOP_RT_PRIORITY, RT_PRIORITY_ENV
from vs_common.transport import PROFILES_ENV, UDP_LOOPBACK_PROFILE
from vs_model.errors import ModelError


def spec(name: str, sim: bool = True, clock: str = "realtime", fs: float = 100.0, **kw):
    (s,) = [n for n in build_graph("servo", sim, clock, fs, 1.0, None, [], **kw) if n.name == name]
    return s


def test_rig_and_sim_actuators_publish_synchronously_on_the_udp_loopback_transport():
    assert PROFILES_ENV not in spec("actuator", sim=False).env
    assert PROFILES_ENV not in spec("actuator").env
    assert spec("actuator", sim=False).params["driver"] == "null"
    env = node_environment({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    assert env[PROFILES_ENV] == str(UDP_LOOPBACK_PROFILE) and UDP_LOOPBACK_PROFILE.is_file()


@pytest.mark.parametrize(
    "env",
    [
        {PROFILES_ENV: "/my/profile.xml"},  # the user's profile wins
        {PROFILES_ENV: ""},  # an explicit empty value: Fast DDS's own default
        {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"},  # a multi-host rig: its interfaces
        {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"},  # another DDS
    ],
)
def test_the_default_transport_leaves_a_users_choice_alone(env):
    assert node_environment(dict(env)).get(PROFILES_ENV) == env.get(PROFILES_ENV)


def test_one_actuation_delay_for_actuator_and_controller():
    """Default: none in lockstep (the paper's idealisation); live: one frame period, at least
    the 6 ms latency budget; --actuation-delay sets both."""
    assert spec("actuator", clock="lockstep").params["actuation_delay"] == "0.0"
    assert spec("controller", fs=100.0).params["actuation_delay"] == "0.01"
    assert spec("controller", fs=500.0).params["actuation_delay"] == "0.006"
    assert spec("actuator", fs=1000.0).params["actuation_delay"] == "0.006"
    both = {
        spec(n, fs=500.0, actuation_delay=0.006).params["actuation_delay"]
        for n in ("actuator", "controller")
    }
    assert both == {"0.006"}
    with pytest.raises(ModelError, match=r"--actuation-delay must be in \[0, 1\] s"):
        spec("actuator", actuation_delay=-0.001)


def test_a_live_recording_leaves_out_the_ground_truth_and_lockstep_keeps_it(tmp_path):
    live = [
        n
        for n in build_graph("servo", True, "realtime", 500.0, 1.0, str(tmp_path / "a"), [])
        if n.name == "recorder"
    ][0]
    assert "sim/true_position" not in live.params["topics"]
    assert "actuator/encoder" in live.params["topics"]
    lock = [
        n
        for n in build_graph("servo", True, "lockstep", 500.0, 1.0, str(tmp_path / "b"), [])
        if n.name == "recorder"
    ][0]
    assert "topics" not in lock.params  # the recorder's default: every known topic but images


def test_a_container_takes_the_place_of_its_last_node_and_carries_their_parameters(tmp_path):
    nodes = build_graph("servo", True, "realtime", 500.0, 1.0, str(tmp_path / "bag"), [])
    names = [n.name for n in nodes]
    assert names == ["recorder", "tracker", "controller", "actuator", "sim"]
    out = compose(nodes, ["tracker", "controller", "actuator"], tmp_path / "logs")
    assert [n.name for n in out] == ["recorder", CONTAINER, "sim"]  # the frame source last
    box = out[1]
    assert box.members == ["tracker", "controller", "actuator"]
    assert box.args() == ["-p", f"spec:={tmp_path / 'logs' / 'container.json'}"]
    spec = json.loads((tmp_path / "logs" / "container.json").read_text())
    assert [n["exe"] for n in spec["nodes"]] == ["tracker_node", "controller_node", "actuator_node"]
    assert spec["nodes"][2]["params"]["actuation_delay"] == "0.006"
    assert spec["ends_with"] == []  # the sim ends the run; the container is stopped with it
    # with the frame source inside, the container ends the run, and stays last
    out = compose(nodes, ["tracker", "sim"], tmp_path / "logs2")
    assert [n.name for n in out] == ["recorder", "controller", "actuator", CONTAINER]
    spec = json.loads((tmp_path / "logs2" / "container.json").read_text())
    assert spec["ends_with"] == ["sim"]
    # the frame source inside: its nodes deliver within the process; outside, they do not
    # (the sim would count readers that are not on DDS)
    assert spec["intra_process"] is True
    assert json.loads((tmp_path / "logs" / "container.json").read_text())["intra_process"] is False


def test_compose_loop_names_the_loops_nodes_the_graph_runs():
    servo = build_graph("servo", True, "realtime", 500.0, 1.0, "bag", [])
    assert composed_names(servo, "loop") == ["tracker", "controller", "actuator", "sim"]
    ident = build_graph("ident", True, "realtime", 500.0, 0.0, None, [])
    assert set(composed_names(ident, "loop")) == {"ident", "tracker", "actuator", "sim"}
    assert composed_names(servo, "tracker,sim") == ["tracker", "sim"]
    assert composed_names(servo, None) == []


def test_compose_refuses_a_node_the_graph_does_not_run(tmp_path):
    nodes = build_graph("sense", True, "realtime", 100.0, 1.0, None, [])
    with pytest.raises(ModelError, match="--compose names node 'controller'"):
        compose(nodes, ["tracker", "controller"], tmp_path)
    assert compose(nodes, ["tracker"], tmp_path) == nodes  # one node: nothing to compose


def test_live_loop_nodes_run_at_real_time_priority_and_the_recorder_below_them(tmp_path):
    """Live: every node but the recorder gets VS_RT_PRIORITY (default 10, --rt-priority sets
    it, 0 for normal scheduling), the recorder '1' below a real-time loop, '0' (normal, niced)
    below a loop at 1 or normal; lockstep none (time waits for the computation); a priority
    outside 0..99 is refused in one line."""
    nodes = build_graph("servo", True, "realtime", 500.0, 1.0, str(tmp_path / "a"), [])
    prio = {n.name: n.env.get(RT_PRIORITY_ENV) for n in nodes}
    assert prio.pop("recorder") == "1"
    for loop, recorder in ((0, "0"), (1, "0"), (2, "1"), (99, "1")):
        bag = str(tmp_path / f"r{loop}")
        graph = build_graph("servo", True, "realtime", 500.0, 1.0, bag, [], rt_priority=loop)
        assert {n.name: n.env[RT_PRIORITY_ENV] for n in graph}["recorder"] == recorder
    assert set(prio) == {"tracker", "controller", "actuator", "sim"}
    assert set(prio.values()) == {str(LOOP_RT_PRIORITY)} == {"10"}
    rig = build_graph("servo", False, "realtime", 500.0, 1.0, None, [], rt_priority=30)
    assert {n.name: n.env[RT_PRIORITY_ENV] for n in rig}["camera"] == "30"
    off = build_graph("servo", True, "realtime", 500.0, 1.0, None, [], rt_priority=0)
    assert {n.env[RT_PRIORITY_ENV] for n in off} == {"0"}
    lock = build_graph("servo", True, "lockstep", 500.0, 1.0, str(tmp_path / "b"), [])
    assert all(RT_PRIORITY_ENV not in n.env for n in lock)
    with pytest.raises(ModelError, match="--rt-priority must be in 0 to 99, got 100"):
        build_graph("servo", True, "realtime", 500.0, 1.0, None, [], rt_priority=100)
    (container,) = [
        n
        for n in compose(nodes, ["tracker", "controller", "actuator"], tmp_path)
        if n.name == CONTAINER
    ]
    assert container.env[RT_PRIORITY_ENV] == "10"
    (with_recorder,) = [
        n for n in compose(nodes, ["recorder", "tracker"], tmp_path) if n.name == CONTAINER
    ]
    assert with_recorder.env[RT_PRIORITY_ENV] == "10"  # its most urgent member's


def test_a_dead_node_is_named_in_one_line_with_its_signal_or_status():
    from vs_bringup.launch import death_line

    last = "[WARN] [1797600389.5] [tracker]: marker lost: publishing NaN until it returns"
    assert death_line("tracker", -9, last) == (
        "vs launch: tracker was killed by SIGKILL (exit status -9); its last line: marker lost:"
        " publishing NaN until it returns"
    )
    assert death_line("tracker", 2, "tracker_node: error: bad").startswith(
        "vs launch: tracker exited with status 2; its last line: tracker_node: error: bad"
    )
    assert "killed by signal 77" in death_line("sim", -77, "")


def test_the_actuator_keeps_its_stops_in_the_runs_log_folder(tmp_path):
    from vs_bringup.launch import build_graph, keep_stops

    nodes = build_graph("servo", True, "realtime", 100.0, 1.0, None, [])
    keep_stops(nodes, tmp_path)
    actuator = next(n for n in nodes if n.name == "actuator")
    assert actuator.params["stop_file"] == str(tmp_path / "actuator.stop")
    assert all("stop_file" not in n.params for n in nodes if n.name != "actuator")
