from setuptools import find_packages, setup

PACKAGE = "vs_monitor"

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
    install_requires=["setuptools", "vs_common", "vs_model", "vs_analysis"],
    zip_safe=True,
    description="The model-health monitor node: does the design model still fit the loop?",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "monitor_node = vs_monitor:monitor_node",
        ],
    },
)
