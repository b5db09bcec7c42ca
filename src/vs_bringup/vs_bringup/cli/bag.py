"""The `vs bag` verb: looking after recorded bags (`vs bag repair BAG`)."""

from __future__ import annotations

import argparse

from .common import Parser


def cmd_repair(args: argparse.Namespace) -> int:
    from vs_bags.repair import main_repair

    return main_repair(args.bag)


def add(sub: argparse._SubParsersAction) -> None:
    """The `vs bag` verb's part of the parser."""
    bg = sub.add_parser("bag", help="look after recorded bags")
    bg_sub = bg.add_subparsers(dest="bag_command", required=True, parser_class=Parser)
    rp = bg_sub.add_parser(
        "repair",
        help="rebuild a bag whose recorder was killed (what ros2 bag reindex rebuilds:"
        " metadata.yaml, the MCAP summary)",
    )
    rp.add_argument("bag", metavar="BAG", help="rosbag2 folder (MCAP)")
    rp.set_defaults(func=cmd_repair)
