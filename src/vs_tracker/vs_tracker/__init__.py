"""Centroid extraction (pure) and the tracker node."""

# Console scripts (setup.py): the node module is imported only when the script runs, so an
# install without ROS 2 gets one line (vs_common.entry), not a traceback.


def tracker_node() -> int:
    """Console script `tracker_node`."""
    from vs_common.entry import run_main

    return run_main("vs_tracker.tracker_node:main", "tracker_node")
