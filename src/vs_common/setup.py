from setuptools import find_packages, setup

PACKAGE = "vs_common"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["*.xml"]},  # the Fast DDS profile (vs_common.transport)
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    # what pip installs (none of it ROS: rclpy and the message packages come from ROS 2;
    # README, "Install")
    install_requires=["setuptools", "numpy"],
    zip_safe=True,
    description="rclpy helpers shared by the nodes: QoS, ranged parameters, stamps, main.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [],
    },
)
