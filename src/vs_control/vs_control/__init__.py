"""Controller synthesis (P, deadbeat, RST), loop simulation, controller and ident nodes."""

# Console scripts (setup.py): the node module is imported only when the script runs, so an
# install without ROS 2 gets one line (vs_common.entry), not a traceback.


def controller_node() -> int:
    """Console script `controller_node`."""
    from vs_common.entry import run_main

    return run_main("vs_control.controller_node:main", "controller_node")


def ident_node() -> int:
    """Console script `ident_node`."""
    from vs_common.entry import run_main

    return run_main("vs_control.encoder_loop_node:ident_main", "ident_node")


def calibrate_node() -> int:
    """Console script `calibrate_node`."""
    from vs_common.entry import run_main

    return run_main("vs_control.encoder_loop_node:calibrate_main", "calibrate_node")
