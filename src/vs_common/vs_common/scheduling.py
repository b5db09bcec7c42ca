"""A node process's CPU scheduling: real-time priority for the loop, normal for the rest.

On a live clock a frame's work has a deadline (the next frame); under normal scheduling any
other runnable process (the recorder, the host's other tenants) can hold a core past it. A
SCHED_FIFO process runs as soon as it is runnable, ahead of every normal one; the kernel's
real-time throttling (kernel.sched_rt_runtime_us, 95 % by default) still leaves the others
some time if one spins. No ROS here: the launcher sets the variable, the node applies it.
"""

from __future__ import annotations

import os

RT_PRIORITY_ENV = "VS_RT_PRIORITY"  # a node process's real-time priority (realtime_priority)
LOOP_RT_PRIORITY = 10  # the live loop's nodes (vs launch --rt-priority)


def realtime_priority(value: str | None) -> str:
    """Apply a process's scheduling from VS_RT_PRIORITY's `value`: 1 to 99 puts this thread,
    and every thread it starts later (rclpy's, Fast DDS's), under SCHED_FIFO at that priority;
    '0' under normal scheduling (SCHED_OTHER); unset leaves the policy as inherited (chrt
    works). Returns one line saying what is in effect; never raises."""
    if value is None or value.strip() == "":
        policy = os.sched_getscheduler(0) if hasattr(os, "sched_getscheduler") else 0
        if hasattr(os, "SCHED_FIFO") and policy in (os.SCHED_FIFO, os.SCHED_RR):
            return f"real-time priority {os.sched_getparam(0).sched_priority} (inherited)"
        return "normal scheduling"
    try:
        priority = int(value)
    except ValueError:
        return f"{RT_PRIORITY_ENV}={value!r} is not a priority (0 to 99): scheduling unchanged"
    if not 0 <= priority <= 99 or not hasattr(os, "SCHED_FIFO"):
        return f"real-time priority {priority} not available (0 to 99, Linux): scheduling unchanged"
    try:
        if priority == 0:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
            return "normal scheduling"
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        return (
            f"real-time priority {priority} not permitted (needs root, CAP_SYS_NICE or an"
            " rtprio limit, e.g. in /etc/security/limits.conf): normal scheduling"
        )
    return f"real-time priority {priority} (SCHED_FIFO)"
