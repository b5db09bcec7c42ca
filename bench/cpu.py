"""Where a frame's CPU goes: each child process's user and system time over a run.

`CpuSampler` (a context manager) reads /proc/PID/stat of this process's children every
SAMPLE_S; `steady_rates` gives each one's CPU use while it runs steadily. A process is named
by its console script (`sim_node`, `container_node`) or by the floor's role (`python -m
bench.floor source`).
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import numpy as np

SAMPLE_S = 0.5
TICK_S = 1.0 / os.sysconf("SC_CLK_TCK")


def process_name(cmd: list[str]) -> str | None:
    """The process's name in the tables, None for a process of no interest."""
    names = [Path(c).name for c in cmd[:2]]
    node = next((n for n in names if n.endswith("_node")), None)
    if node is not None:
        return node.removesuffix("_node")
    if len(cmd) > 3 and cmd[1:3] == ["-m", "bench.floor"]:
        return f"floor {cmd[3]}"
    return None


def child_cpu(parent: int) -> dict[int, tuple[str, float, float]]:
    """{pid: (name, user s, system s)} for the named children of `parent`."""
    out = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            raw = (entry / "cmdline").read_bytes()
            cmd = [c.decode(errors="replace") for c in raw.split(b"\0")]
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if int(fields[1]) != parent:
            continue
        name = process_name(cmd)
        if name is not None:
            out[int(entry.name)] = (name, int(fields[11]) * TICK_S, int(fields[12]) * TICK_S)
    return out


class CpuSampler:
    """Each named child process's CPU use while the block runs: its cumulative user and system
    time every SAMPLE_S (about 5 ms of this process's CPU a scan of /proc)."""

    def __init__(self, parent: int | None = None) -> None:
        self.parent = os.getpid() if parent is None else parent
        self.series: dict[int, tuple[str, list[tuple[float, float]]]] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(SAMPLE_S):
            now = time.monotonic()
            for pid, (name, user, system) in child_cpu(self.parent).items():
                self.series.setdefault(pid, (name, []))[1].append((now, user + system))

    def __enter__(self) -> CpuSampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def steady_rates(self) -> dict[str, float]:
        """{name: CPU s per wall s}, each process's median over its sample intervals (its
        start-up, an interpreter importing, and its shutdown fall outside the median), the
        processes of one name summed."""
        out: dict[str, float] = {}
        for name, rows in self.series.values():
            if len(rows) < 3:
                continue
            t, cpu = np.array(rows).T
            rate = float(np.median(np.diff(cpu) / np.diff(t)))
            out[name] = out.get(name, 0.0) + rate
        return out
