"""The `vs design` verb: a deadbeat or RST controller designed from a model."""

from __future__ import annotations

import argparse

import numpy as np

from .common import add_model_args, model_from_args, positive, write_json


def cmd_design(args: argparse.Namespace) -> int:
    from vs_control.design import DesignRequest, design, design_json

    model = model_from_args(args)
    request = DesignRequest(
        kind=args.kind,
        reference=args.reference,
        natural_period=args.natural_period,
        natural_frequency=args.natural_frequency,
        damping=args.damping,
        integrator=args.integrator,
        cancel_radius=args.cancel_radius,
    )
    controller = design(model, request)
    other = None
    if args.evaluate_on:
        other = model_from_args(args, args.evaluate_on)
        if args.gain is None:
            other = other.with_loop_gain(model.loop_gain)
    data = design_json(controller, model, request, other)
    if args.json != "-":
        print(f"{args.kind} for {model.describe()}, K = {model.loop_gain:g}")
        print(f"  S = {np.round(controller.s, 6).tolist()}")
        print(f"  R = {np.round(controller.r, 6).tolist()}")
        print(f"  T = {np.round(controller.t, 6).tolist()}")
        print(f"  {data['difference_equation']}")
        radii = ", ".join(f"{p['abs']:.4g}" for p in data["poles"])
        print(f"  closed-loop pole radii: {radii or 'none'}  stable: {data['stable']}")
        if data["settling_samples"] is not None:
            n = int(data["settling_samples"])
            print(f"  step settles in {n} samples ({n / model.frame_rate * 1e3:.1f} ms)")
        if other is not None:
            ev = data["evaluated_on"]
            radii = ", ".join(f"{p['abs']:.4g}" for p in ev["poles"])
            print(f"  on {other.describe()}: pole radii {radii}  stable: {ev['stable']}")
    write_json(data, args.json)
    return 0


def add(sub: argparse._SubParsersAction) -> None:
    """The `vs design` verb's part of the parser."""
    d = sub.add_parser("design", help="design a deadbeat or RST controller from a model")
    d.add_argument("kind", choices=["deadbeat", "rst"])
    add_model_args(d)
    d.add_argument(
        "--reference",
        choices=["step", "ramp"],
        default="step",
        help="deadbeat: reference to track with zero error",
    )
    d.add_argument(
        "--natural-period",
        type=positive,
        default=10.0,
        help="rst: N = 1/(omega_n T), samples (the paper's 'omega_n T = 10')",
    )
    d.add_argument("--natural-frequency", type=positive, help="rst: omega_n, rad/s (overrides N)")
    d.add_argument("--damping", type=positive, default=2**-0.5, help="rst: damping ratio")
    d.add_argument("--integrator", action="store_true", help="rst: add an integrator")
    d.add_argument(
        "--cancel-radius",
        type=positive,
        default=0.9,
        help="compensate plant poles and zeros with |z| below this",
    )
    d.add_argument(
        "--evaluate-on",
        metavar="MODEL",
        help="also report the closed-loop poles on another model's plant",
    )
    d.add_argument("--json", metavar="FILE", help="write the design as JSON ('-' for stdout)")
    d.set_defaults(func=cmd_design)
