"""Graph specs: which nodes, with which parameters and environment."""

from vs_bringup.launch import build_graph

MODE = "RMW_FASTRTPS_PUBLICATION_MODE"


def actuator(sim: bool):
    (spec,) = [
        n
        for n in build_graph("servo", sim, "realtime", 100.0, 1.0, None, [])
        if n.name == "actuator"
    ]
    return spec


def test_rig_actuator_publishes_asynchronously_and_the_sims_does_not(monkeypatch):
    monkeypatch.delenv(MODE, raising=False)
    assert actuator(sim=False).env == {MODE: "ASYNCHRONOUS"}
    assert actuator(sim=False).params["driver"] == "null"
    assert actuator(sim=True).env == {}
    monkeypatch.setenv(MODE, "SYNCHRONOUS")  # the user's choice wins
    assert actuator(sim=False).env == {MODE: "SYNCHRONOUS"}
