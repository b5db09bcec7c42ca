"""Where a frame's CPU goes: each child process's user and system time over a run.

`CpuSampler` (a context manager) reads /proc/PID/stat of this process's children every
SAMPLE_S and keeps each one's last cumulative user and system time, so a process that has
ended keeps its figure. A process is named by its console script (`sim_node`, `container_node`)
or by the floor's role (`python -m bench.floor source`).
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

SAMPLE_S = 0.25
TICK_S = 1.0 / os.sysconf("SC_CLK_TCK")


def _name(cmd: list[str]) -> str | None:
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
        name = _name(cmd)
        if name is not None:
            out[int(entry.name)] = (name, int(fields[11]) * TICK_S, int(fields[12]) * TICK_S)
    return out


class CpuSampler:
    """CPU seconds (user, system) per named child process, sampled while the block runs."""

    def __init__(self, parent: int | None = None) -> None:
        self.parent = os.getpid() if parent is None else parent
        self.last: dict[int, tuple[str, float, float]] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(SAMPLE_S):
            self.last.update(child_cpu(self.parent))

    def __enter__(self) -> CpuSampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def per_process(self) -> dict[str, tuple[float, float]]:
        """{name: (user s, system s)}, processes of the same name summed."""
        out: dict[str, tuple[float, float]] = {}
        for name, user, system in self.last.values():
            u, s = out.get(name, (0.0, 0.0))
            out[name] = (u + user, s + system)
        return out
