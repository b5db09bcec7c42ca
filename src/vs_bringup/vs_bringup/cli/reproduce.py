"""The `vs reproduce` verb: the paper's claims, one by one."""

from __future__ import annotations

import argparse
from pathlib import Path


def cmd_reproduce(args: argparse.Namespace) -> int:
    from vs_experiments.reproduce import reproduce

    claims = reproduce(Path(args.out), args.quick)
    bad = [str(c["id"]) for c in claims if not c["agrees"]]
    print(
        f"{len(claims)} claims: {len(claims) - len(bad)} agree, {len(bad)} disagree "
        f"({', '.join(bad)}): see {args.out}/claims.md for why"
    )
    return 0


def add(sub: argparse._SubParsersAction) -> None:
    """The `vs reproduce` verb's part of the parser."""
    rp = sub.add_parser(
        "reproduce", help="the paper's experiments in the simulator, claim by claim"
    )
    rp.add_argument("--out", default="reproduce_out", help="output directory")
    rp.add_argument("--quick", action="store_true", help="fewer frequencies (for tests)")
    rp.set_defaults(func=cmd_reproduce)
