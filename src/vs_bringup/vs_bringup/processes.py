"""Node processes with bounded lifetimes: started from the environment's bin in sessions of
their own, always stopped (SIGTERM, then SIGKILL after a grace period), DDS kept on this host
unless the caller says not.

Their own session: a terminal's Ctrl-C reaches the launcher alone, which then stops every node
with SIGTERM. A node takes SIGTERM as it takes SIGINT once started (vs_common.node), and a
node still importing ends by the default SIGTERM action, without the KeyboardInterrupt
traceback a SIGINT raised in its imports would print."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from vs_common.node import STOP_WITH_PARENT
from vs_common.transport import default_transport

from .shm import remove_stale

BIN = Path(sys.executable).parent


def ros_environment(domain: int | None = None) -> dict[str, str]:
    """os.environ with LOCALHOST discovery by default and, if given, a domain id."""
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if domain is not None:
        env["ROS_DOMAIN_ID"] = str(domain)
    return env


def node_environment(
    base: dict[str, str] | None = None, extra: dict[str, str] | None = None
) -> dict[str, str]:
    """The environment of a node process: `base` (default os.environ) plus `extra`, the
    project's default transport (vs_common.transport), and the node stops if its starter dies
    (no orphans on the DDS domain)."""
    env = {**(base if base is not None else os.environ), **(extra or {})}
    env.setdefault(STOP_WITH_PARENT, "1")
    # a node's matrices are tiny: BLAS threads would only fight the loop for the two cores
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env.setdefault("OMP_NUM_THREADS", "1")
    default_transport(env)
    return env


class Processes:
    """A set of started node processes; `stop_all` ends every one of them."""

    def __init__(self, env: dict[str, str] | None = None) -> None:
        self.env = env
        self.procs: list[subprocess.Popen] = []

    def start(
        self,
        exe: str,
        *ros_args: str,
        log: Path | None = None,
        env: dict[str, str] | None = None,
    ) -> subprocess.Popen:
        """Start `exe` (a console script beside this Python) with --ros-args; `env` is added to
        the environment."""
        cmd = [str(BIN / exe), "--ros-args", *ros_args]
        out = open(log, "w") if log else subprocess.DEVNULL  # noqa: SIM115
        p = subprocess.Popen(
            cmd,
            stdout=out,
            stderr=subprocess.STDOUT,
            text=True,
            env=node_environment(self.env, env),
            start_new_session=True,
        )
        self.procs.append(p)
        return p

    def stop_all(self, grace: float = 5.0) -> list[int]:
        """SIGTERM every running process, SIGKILL those still alive after `grace` s; exit
        codes."""
        for p in self.procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + grace
        for p in self.procs:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=5.0)
        codes = [p.returncode for p in self.procs]
        self.procs.clear()
        if any(c is not None and c < 0 for c in codes):  # killed: its DDS files stay behind
            remove_stale()
        return codes
