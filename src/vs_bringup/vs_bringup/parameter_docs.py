"""docs/parameters.md from the nodes' parameter tables: `python -m vs_bringup.parameter_docs
[OUT]` (default: print). A test keeps the committed page equal to what this writes."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

from .nodes import CLASSES, NODE_NAMES

HEADER = """# Node parameters

Generated from each node's parameter table (`python -m vs_bringup.parameter_docs
docs/parameters.md`; `NODE --help` prints the same). "set at runtime": applied when set
through the parameter services (validated; the actuator's driver parameters only while it is
unconfigured); every other parameter is read-only, so a set is refused, never ignored. Set
them with `--ros-args -p NAME:=VALUE`, a parameter file (`config/servo.yaml`, keys
`/**/NODE`), or `vs launch --set NODE.NAME=VALUE`. The QoS profiles are defined in
`vs_common/qos.py`.
"""


def page() -> str:
    """The whole page."""
    parts = [HEADER]
    for exe, target in CLASSES.items():
        module, _, name = target.partition(":")
        cls = getattr(importlib.import_module(module), name)
        doc = (cls.__doc__ or "").strip().splitlines()[0]
        parts.append(f"## `{exe}` (node `{NODE_NAMES[exe]}`)\n\n{doc}\n")
        parts.append("\n".join(cls.PARAMETERS.table()) + "\n")
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    text = page()
    if argv:
        Path(argv[0]).write_text(text)
    else:
        print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
