from setuptools import find_packages, setup

PACKAGE = "vs_tracker"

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
    description="Centroid extraction (pure) and the tracker node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "tracker_node = vs_tracker:tracker_node",
        ],
    },
)
