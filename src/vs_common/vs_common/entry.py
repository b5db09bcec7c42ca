"""How a node's console script starts, importable without ROS 2.

Each package's console scripts are small functions in its `__init__` that call `run_main` with
the node module's main: that module (and with it rclpy and the message packages) is imported
only when the script runs, so an install without ROS 2 says so in one line (exit 2) instead of
a ModuleNotFoundError traceback.
"""

from __future__ import annotations

import importlib
import sys

# what an install without ROS 2 lacks (README, "Install")
ROS_MODULES = frozenset(
    {
        "rclpy",
        "rosidl_runtime_py",
        "builtin_interfaces",
        "std_msgs",
        "std_srvs",
        "sensor_msgs",
        "geometry_msgs",
        "diagnostic_msgs",
        "rcl_interfaces",
        "lifecycle_msgs",
        "rosgraph_msgs",
    }
)


def missing_ros(exc: ModuleNotFoundError) -> bool:
    """The import failed because ROS 2 is not installed (not a bug of ours)."""
    return (exc.name or "").split(".")[0] in ROS_MODULES


def run_main(target: str, exe: str) -> int:
    """Import `target` ('module:function', a node's main) and call it; without ROS 2, one line
    on stderr and 2; a Ctrl-C during the imports (before the node takes SIGINT itself) ends
    it quietly with 130."""
    module, _, function = target.partition(":")
    try:
        main = getattr(importlib.import_module(module), function)
        return int(main())
    except ModuleNotFoundError as exc:
        if not missing_ros(exc):
            raise
        print(
            f"{exe}: error: this node needs ROS 2 ({exc.name} is not installed): `make setup`"
            " installs the ROS 2 Jazzy wheels, or source a ROS 2 install",
            file=sys.stderr,
        )
        return 2
    except KeyboardInterrupt:  # Ctrl-C before the node took the signals (its imports)
        return 130
