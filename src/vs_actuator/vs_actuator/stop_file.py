"""A latched stop that outlives the actuator's process: written when a stop latches, removed
by the reset, read at start. An actuator killed while stopped and started again (by a
supervisor, with the same parameters) starts stopped: only a deliberate reset clears a stop,
a restart does not (IEC 60204-1, 7.5: no automatic restart after an interruption)."""

from __future__ import annotations

import json
import os
from pathlib import Path


class StopFile:
    """The stop's file at `path` (None: the stop lives only as long as the process)."""

    def __init__(self, path: str | Path | None) -> None:
        self.path = Path(path) if path else None

    def write(self, source: str, why: str) -> str | None:
        """Record a latched stop; None, or why it could not be written."""
        if self.path is None:
            return None
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            tmp.write_text(json.dumps({"source": source, "why": why}))
            os.replace(tmp, self.path)  # whole or not at all
        except OSError as exc:
            return f"stop file {self.path}: {exc.strerror or exc}"
        return None

    def read(self) -> tuple[str, str] | None:
        """(source, why) of a stop latched by an earlier process, or None. A file that cannot
        be read or parsed still counts as a stop (the safe reading)."""
        if self.path is None or not self.path.exists():
            return None
        try:
            data = json.loads(self.path.read_text())
            return str(data["source"]), str(data.get("why", ""))
        except (OSError, ValueError, KeyError, TypeError):
            return "unknown", f"unreadable stop file {self.path}"

    def clear(self) -> str | None:
        """The stop was reset: remove the file; None, or why it could not be removed."""
        if self.path is None:
            return None
        try:
            self.path.unlink(missing_ok=True)
        except OSError as exc:
            return f"stop file {self.path}: {exc.strerror or exc}"
        return None
