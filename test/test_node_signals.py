"""How the launcher and the tests stop node processes (vs_bringup.processes) against how the
nodes take signals (vs_common.node, vs_common.entry)."""

from __future__ import annotations


def test_a_node_stopped_during_its_imports_leaves_no_traceback(tmp_path, monkeypatch):
    """Stopped as the launcher stops it (vs_bringup.processes: SIGTERM, its own session) 0.05
    to 0.4 s after start, in rclpy's and the messages' imports or the node's start: no
    traceback in its log. A `vs launch` aborted early used to leave a KeyboardInterrupt
    traceback in sim.log (the terminal's SIGINT reached the nodes in their imports)."""
    import time

    from vs_bringup.processes import Processes

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_DOMAIN_ID", "97")
    for delay in (0.05, 0.15, 0.4, 1.0):
        procs = Processes()
        log = tmp_path / f"tracker{delay}.log"
        procs.start("tracker_node", log=log)
        time.sleep(delay)
        codes = procs.stop_all()
        assert "Traceback" not in log.read_text(), (delay, log.read_text())
        assert codes[0] in (0, -15), (delay, codes)  # stopped cleanly, or ended importing
