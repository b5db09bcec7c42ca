from setuptools import find_packages, setup

PACKAGE = "vs_bags"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    # what pip installs (no ROS: rosbags reads and writes bags without it)
    install_requires=["setuptools", "numpy", "rosbags", "ruamel.yaml"],
    zip_safe=True,
    description="Bag I/O, ROS-free: the reader, the writer's messages, one typestore (rosbags).",
    license="Apache-2.0",
)
