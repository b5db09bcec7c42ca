from setuptools import find_packages, setup

PACKAGE = "vs_camera"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    # what pip installs (none of it ROS: rclpy and the message packages come from ROS 2;
    # README, "Install")
    install_requires=["setuptools", "vs_common", "numpy", "opencv-python-headless"],
    zip_safe=True,
    description="Camera node for a real device, a video file or an image folder (OpenCV).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "camera_node = vs_camera:camera_node",
        ],
    },
)
