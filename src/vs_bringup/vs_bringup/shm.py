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
from typing import BinaryIO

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


def _lock_all(paths: list[Path]) -> list[BinaryIO] | None:
    """Open files holding an exclusive lock on every path, or None if one is locked."""
    held: list[BinaryIO] = []
    for path in paths:
        f = open(path, "ab")  # noqa: SIM115 - kept open: the lock lasts while it is
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            for g in held:
                g.close()
            return None
        held.append(f)
    return held


def remove_stale(directory: Path = SHM) -> int:
    """Remove the stale Fast DDS files in `directory`; returns how many were removed.

    As Fast DDS's own cleaner: only a segment or port that has a lock file, every lock free.
    The locks are held while the files go, and the mappings are read again just before, so a
    participant that opens the same port meanwhile keeps it.
    """
    try:
        present = set(os.listdir(directory))
    except OSError:
        return 0
    removed = 0
    for base in sorted(n for n in present if _NAME.match(n)):
        locks = [directory / n for n in (f"{base}_el", f"{base}_sl") if n in present]
        if not locks:
            continue
        try:
            held = _lock_all(locks)
        except OSError:  # vanished, or not ours to open
            continue
        if held is None:
            continue
        try:
            if directory == SHM and base in _mapped():
                continue
            for path in (directory / base, directory / f"sem.{base}_mutex", *locks):
                try:
                    path.unlink()
                    removed += 1
                except FileNotFoundError:
                    pass
        except OSError:  # another user's file: not ours to remove
            continue
        finally:
            for f in held:
                f.close()
    return removed
