"""Simulated camera-and-motor rig with exposure-integrated rendering and switchable effects."""

# Console scripts (setup.py): the node module is imported only when the script runs, so an
# install without ROS 2 gets one line (vs_common.entry), not a traceback.


def sim_node() -> int:
    """Console script `sim_node`."""
    from vs_common.entry import run_main

    return run_main("vs_sim.sim_node:main", "sim_node")
