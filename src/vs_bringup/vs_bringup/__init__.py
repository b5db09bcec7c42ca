"""The vs command, the graph launcher, the composed container, parameter files."""

# Console scripts (setup.py): the node module is imported only when the script runs, so an
# install without ROS 2 gets one line (vs_common.entry), not a traceback.


def container_node() -> int:
    """Console script `container_node`."""
    from vs_common.entry import run_main

    return run_main("vs_bringup.composed:container_main", "container_node")
