"""The hardware boundary: limits, watchdog, drivers; actuator node."""

# Console scripts (setup.py): the node module is imported only when the script runs, so an
# install without ROS 2 gets one line (vs_common.entry), not a traceback.


def actuator_node() -> int:
    """Console script `actuator_node`."""
    from vs_common.entry import run_main

    return run_main("vs_actuator.actuator_node:main", "actuator_node")
