"""The model-health monitor node: the design model against the running loop, window by window."""

# Console scripts (setup.py): the node module is imported only when the script runs, so an
# install without ROS 2 gets one line (vs_common.entry), not a traceback.


def monitor_node() -> int:
    """Console script `monitor_node`."""
    from vs_common.entry import run_main

    return run_main("vs_monitor.monitor_node:main", "monitor_node")
