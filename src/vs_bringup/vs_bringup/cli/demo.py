"""The `vs demo` verb: the figures and tables of the demo."""

from __future__ import annotations

import argparse
from pathlib import Path


def cmd_demo(args: argparse.Namespace) -> int:
    from ..demo import run_demo

    run_demo(Path(args.out))
    return 0


def add(sub: argparse._SubParsersAction) -> None:
    """The `vs demo` verb's part of the parser."""
    m = sub.add_parser("demo", help="the model and controller-design demo (figures and tables)")
    m.add_argument("--out", default="demo_out", help="output directory")
    m.set_defaults(func=cmd_demo)
