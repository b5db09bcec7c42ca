from setuptools import find_packages, setup

PACKAGE = "vs_experiments"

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
    install_requires=[
        "setuptools",
        *("vs_model", "vs_bags", "vs_common", "vs_control", "vs_actuator"),
        *("vs_sim", "vs_tracker", "vs_analysis"),
        *("numpy", "rosbags"),
    ],
    zip_safe=True,
    description="Experiments without a graph: the offline rig and loop, the paper's claims"
    " reproduced, reports of recorded runs.",
    license="Apache-2.0",
)
