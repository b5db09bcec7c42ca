"""The `vs call` and `vs set` verbs: a running graph's Trigger services and parameters."""

from __future__ import annotations

import argparse


def cmd_call(args: argparse.Namespace) -> int:
    from vs_bringup.running import call_trigger

    ok, message = call_trigger(args.service, args.namespace, args.timeout)
    print(f"{args.service}: {'done' if ok else 'refused'}: {message}")
    return 0 if ok else 1


def cmd_set(args: argparse.Namespace) -> int:
    from vs_bringup.running import set_parameter

    node, _, name = args.parameter.partition(".")
    if not name:
        raise ValueError(f"name the parameter as NODE.NAME, got {args.parameter!r}")
    ok, reason = set_parameter(node, name, args.value, args.namespace, args.timeout)
    print(f"{args.parameter} = {args.value}: " + ("set" if ok else f"refused: {reason}"))
    return 0 if ok else 1


def add(sub: argparse._SubParsersAction) -> None:
    """The verbs' parts of the parser."""
    ca = sub.add_parser(
        "call",
        help="call a running graph's std_srvs/Trigger service (actuator/reset,"
        " control/load_offered_model, ident/start, ...)",
    )
    ca.add_argument("service", help="service name, relative to --namespace")
    se = sub.add_parser("set", help="set a running node's parameter (those applied at runtime)")
    se.add_argument(
        "parameter", metavar="NODE.NAME", help="e.g. sim.effects, actuator.position_max"
    )
    se.add_argument("value", help="YAML: 0.5, true, \"['exposure:fraction=0.5']\"")
    for p in (ca, se):
        p.add_argument("--namespace", default="", metavar="NS", help="the graph's namespace")
        p.add_argument("--timeout", type=float, default=5.0, metavar="S", help="wait at most S s")
    ca.set_defaults(func=cmd_call)
    se.set_defaults(func=cmd_set)
