"""Camera node for a real device, a video file or an image folder (OpenCV)."""

# Console scripts (setup.py): the node module is imported only when the script runs, so an
# install without ROS 2 gets one line (vs_common.entry), not a traceback.


def camera_node() -> int:
    """Console script `camera_node`."""
    from vs_common.entry import run_main

    return run_main("vs_camera.camera_node:main", "camera_node")
