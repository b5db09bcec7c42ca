"""The `vs` command: one module per verb, each owning its part of the parser. Errors are one
line on stderr and exit status 2, never a traceback."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from vs_bags.reader import BagError
from vs_common.entry import missing_ros
from vs_model.errors import ModelError

from . import analyze, bag, bode, demo, design, launch, reproduce, running, simulate
from .common import Parser, UsageError

__all__ = ["UsageError", "build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of `vs`."""
    p = Parser(prog="vs", description="High-speed visual servoing toolkit.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)

    design.add(sub)
    bode.add(sub)
    launch.add(sub)
    analyze.add(sub)
    bag.add(sub)
    running.add(sub)
    simulate.add(sub)
    reproduce.add(sub)
    demo.add(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of `vs`."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return int(args.func(args))
    except (UsageError, ModelError, OSError, RuntimeError, ValueError, BagError) as exc:
        print(f"vs: error: {exc}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as exc:
        if not missing_ros(exc):
            raise
        print(
            f"vs: error: this command needs ROS 2 ({exc.name} is not installed): `make setup`"
            " installs the ROS 2 Jazzy wheels, or source a ROS 2 install; `vs design`,"
            " `vs bode`, `vs analyze` and `vs simulate` run without it",
            file=sys.stderr,
        )
        return 2
    except KeyboardInterrupt:
        print("vs: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
