"""Graph specs: which nodes, with which parameters and environment."""

import json

import pytest

from vs_bringup.launch import CONTAINER, build_graph, compose
from vs_bringup.processes import node_environment
from vs_common.transport import PROFILES_ENV, UDP_LOOPBACK_PROFILE
from vs_model.errors import ModelError


def spec(name: str, sim: bool = True, clock: str = "realtime", fs: float = 100.0, **kw):
    (s,) = [n for n in build_graph("servo", sim, clock, fs, 1.0, None, [], **kw) if n.name == name]
    return s


def test_rig_and_sim_actuators_publish_synchronously_on_the_udp_loopback_transport():
    assert spec("actuator", sim=False).env == {} == spec("actuator").env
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
    assert json.loads((tmp_path / "logs2" / "container.json").read_text())["ends_with"] == ["sim"]


def test_compose_refuses_a_node_the_graph_does_not_run(tmp_path):
    nodes = build_graph("sense", True, "realtime", 100.0, 1.0, None, [])
    with pytest.raises(ModelError, match="--compose names node 'controller'"):
        compose(nodes, ["tracker", "controller"], tmp_path)
    assert compose(nodes, ["tracker"], tmp_path) == nodes  # one node: nothing to compose
