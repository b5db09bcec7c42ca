from setuptools import find_packages, setup

PACKAGE = "vs_control"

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
    install_requires=["setuptools", "vs_common", "vs_model", "numpy", "PyYAML"],
    zip_safe=True,
    description=(
        "Controller synthesis (P, deadbeat, RST), loop simulation, controller and ident nodes."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "controller_node = vs_control:controller_node",
            "ident_node = vs_control:ident_node",
            "calibrate_node = vs_control:calibrate_node",
        ],
    },
)
