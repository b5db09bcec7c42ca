"""The monitor's judging process: the windows are judged in a process of their own, so the
diagnosis (seconds of interpreter time) never holds the node's subscriptions (no ROS here)."""

from __future__ import annotations

import multiprocessing
import os
import signal
from concurrent.futures import ProcessPoolExecutor

from vs_analysis.frequency import AnalysisError
from vs_analysis.monitor import ExcitedLines, WindowJudge, WindowVerdict
from vs_analysis.monitor_live import DueWindow, judge_window


def _worker_start() -> None:
    """The worker leaves SIGINT and SIGTERM to the node, which shuts it down, and runs at
    normal scheduling whatever the node's (seconds of CPU at a real-time priority would hold
    the host's other work, the recorder's included)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if os.sched_getscheduler(0) != os.SCHED_OTHER:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def judging_process() -> ProcessPoolExecutor:
    """One worker process, started fresh (spawn: the node's DDS threads are not forked)."""
    return ProcessPoolExecutor(
        max_workers=1, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_start
    )


def judged(
    judge: WindowJudge, window: DueWindow, lines: ExcitedLines
) -> tuple[WindowVerdict | str, WindowJudge]:
    """The verdict on a window (or why it was left out) and the judge after it (its last
    diagnosis travels back with it)."""
    try:
        return judge_window(judge, window, lines), judge
    except AnalysisError as exc:
        return str(exc), judge
