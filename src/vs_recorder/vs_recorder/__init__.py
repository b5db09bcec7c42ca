"""The recorder node: the loop's topics to an MCAP bag (rosbags), resent frames stored once."""

# Console scripts (setup.py): the node module is imported only when the script runs, so an
# install without ROS 2 gets one line (vs_common.entry), not a traceback.


def recorder_node() -> int:
    """Console script `recorder_node`."""
    from vs_common.entry import run_main

    return run_main("vs_recorder.recorder_node:main", "recorder_node")
