"""Fast DDS shared-memory files left behind by killed processes, found and removed.

A process that Fast DDS's shared-memory transport served (every node here: rmw_fastrtps adds it
for LOCALHOST discovery) and that dies by SIGKILL leaves its segment, ports and their lock and
mutex files in /dev/shm: about 10 files, 0.5 MB, per process. A file is stale when no live
process maps it and its lock file (`_el`/`_sl`, locked while the owner lives) is free; the test
is Fast DDS's own (`fastdds shm clean`).
"""

from __future__ import annotations

import fcntl
import os
import re
from pathlib import Path

SHM = Path("/dev/shm")
_NAME = re.compile(r"^fastrtps_(?:port\d{1,5}|[0-9a-z]{16})$")


def _mapped() -> set[str]:
    """Names of /dev/shm files some live process has mapped."""
    names: set[str] = set()
    for maps in Path("/proc").glob("[0-9]*/maps"):
        try:
            text = maps.read_text()
        except OSError:  # the process ended, or is not ours to read
            continue
        names.update(Path(line.split()[-1]).name for line in text.splitlines() if str(SHM) in line)
    return names


def _locked(path: Path) -> bool:
    try:
        with open(path, "ab") as f:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return False
    except OSError:
        return True


def remove_stale(directory: Path = SHM) -> int:
    """Remove the stale Fast DDS files in `directory`; returns how many were removed."""
    try:
        present = set(os.listdir(directory))
    except OSError:
        return 0
    mapped = _mapped() if directory == SHM else set()
    removed = 0
    for base in sorted(n for n in present if _NAME.match(n)):
        locks = [f"{base}_el", f"{base}_sl"]
        if base in mapped or any(n in present and _locked(directory / n) for n in locks):
            continue
        for name in (base, *locks, f"sem.{base}_mutex"):
            try:
                (directory / name).unlink()
                removed += 1
            except FileNotFoundError:
                pass
            except OSError:  # another user's file: not ours to remove
                break
    return removed
