from glob import glob

from setuptools import find_packages, setup

PACKAGE = "vs_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml")),
        ("share/" + PACKAGE + "/launch", glob("launch/*.launch.xml")),
    ],
    # what pip installs (none of it ROS: rclpy and the message packages come from ROS 2;
    # README, "Install")
    install_requires=[
        "setuptools",
        "vs_model",
        "vs_analysis",
        "vs_recorder",
        "vs_monitor",
        "vs_bags",
        "vs_experiments",
        "vs_control",
        "vs_sim",
        "vs_tracker",
        "vs_common",
        "vs_camera",
        "vs_actuator",
        "numpy",
        "matplotlib",
        "PyYAML",
    ],
    zip_safe=True,
    description="The vs command, the graph launcher, the composed container, parameter files.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "vs = vs_bringup.cli:main",
            "container_node = vs_bringup:container_node",
        ],
    },
)
