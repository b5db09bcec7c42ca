"""The `vs simulate` verb: an experiment on the simulated rig without ROS, to a bag."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from vs_sim.rig import RIG

from .common import Parser, UsageError, positive


def cmd_simulate(args: argparse.Namespace) -> int:
    from vs_control.identification import SteppedSine
    from vs_control.multisine import Multisine, odd_multisine
    from vs_experiments.offline import sim_model, simulate_ident, write_bag

    if Path(args.record).exists():
        raise UsageError(f"{args.record} exists: choose a new bag name")
    rig = sim_model(args.fs, args.effect, args.interaction_gain)
    args.amplitude = args.amplitude or [0.1]
    plan: SteppedSine | Multisine
    if args.signal == "multisine":
        plan = odd_multisine(
            args.fs,
            args.f_min * args.fs,
            args.f_max * args.fs,
            args.amplitude[0],
            args.periods,
            args.realisations,
            seed=args.seed,
        )
        what = (
            f"an odd multisine, {len(plan.lines)} lines ({len(plan.detection)} left out),"
            f" {plan.realisations} realisations of {plan.periods} periods"
        )
    else:
        plan = SteppedSine(
            args.fs,
            tuple(np.round(np.linspace(args.f_min, args.f_max, args.frequencies) * args.fs, 6)),
            tuple(args.amplitude),
        )
        what = "stepped sines"
    frames = plan.reference().size
    print(f"simulating {rig.describe()}: {frames / args.fs:.1f} s ({frames} frames) of {what}")
    run = simulate_ident(
        rig,
        plan,
        seed=args.seed,
        progress=lambda k, n: print(f"\r  frame {k}/{n}", end="", flush=True),
    )
    print()
    write_bag(run, args.record)
    print(f"wrote {args.record}")
    return 0


def _switch(text: str) -> tuple[float, str]:
    """argparse type: T:EFFECT[:NAME=VALUE,...], the rig's physics from T seconds on."""
    when, _, effect = text.partition(":")
    try:
        t = float(when)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not T:EFFECT (T in s)") from None
    if not (np.isfinite(t) and t >= 0 and effect):
        raise argparse.ArgumentTypeError(f"'{text}' is not T:EFFECT with T >= 0 s")
    return t, effect


def cmd_simulate_servo(args: argparse.Namespace) -> int:
    from vs_control.excitation import servo_excitation
    from vs_control.servo import ServoSettings, build_controller
    from vs_experiments.offline import sim_model, simulate_servo, write_servo_bag

    if Path(args.record).exists():
        raise UsageError(f"{args.record} exists: choose a new bag name")
    settings = ServoSettings(frame_rate=args.fs, reference=args.reference)
    excite = servo_excitation(build_controller(settings), args.fs, args.excite, seed=args.seed)
    rig = sim_model(args.fs, args.effect)
    switches = tuple((t, sim_model(args.fs, [*args.effect, e])) for t, e in args.switch)
    print(
        f"simulating the {args.reference} deadbeat on {rig.describe()}: {args.duration:g} s,"
        f" excitation {args.excite:g} px on {len(excite.plan.lines)} lines"
        + "".join(f"; from {t:g} s: {e}" for t, e in args.switch)
    )
    run = simulate_servo(
        rig, settings, [], args.duration, seed=args.seed, excitation=excite, switches=switches
    )
    write_servo_bag(run, args.record)
    print(f"wrote {args.record}")
    return 0


def _add_effect(p: argparse.ArgumentParser, note: str) -> None:
    """--effect EFFECT[:NAME=VALUE,...], repeatable: the simulated rig's physics."""
    p.add_argument(
        "--effect",
        action="append",
        default=[],
        metavar="EFFECT[:NAME=VALUE,...]",
        help=f"a physical effect of the simulated rig (repeatable; {note})",
    )


def _add_servo(si_sub: argparse._SubParsersAction) -> None:
    """`vs simulate servo`: the visual loop with a small excitation, to a bag."""
    sv = si_sub.add_parser("servo", help="the visual loop with a small excitation, to a bag")
    sv.add_argument("--record", required=True, metavar="BAG", help="new bag to write")
    sv.add_argument("--fs", type=positive, default=200.0, help="frame rate, Hz")
    sv.add_argument("--duration", type=positive, default=12.0, help="s")
    sv.add_argument("--reference", choices=("step", "ramp"), default="step", help="deadbeat")
    sv.add_argument("--excite", type=positive, default=2.0, metavar="PX", help="peak, px")
    _add_effect(sv, "from the start")
    sv.add_argument(
        "--switch",
        type=_switch,
        action="append",
        default=[],
        metavar="T:EFFECT[:NAME=VALUE,...]",
        help="add an effect to the rig from T s on, as an auto-exposure would (repeatable)",
    )
    sv.add_argument("--seed", type=int, default=0, help="noise seed and excitation phases")
    sv.set_defaults(func=cmd_simulate_servo)


def add(sub: argparse._SubParsersAction) -> None:
    """The `vs simulate` verb's part of the parser."""
    si = sub.add_parser("simulate", help="run an experiment on the simulated rig, no ROS")
    si_sub = si.add_subparsers(dest="experiment", required=True, parser_class=Parser)
    sid = si_sub.add_parser("ident", help="the closed-loop identification, to a bag")
    sid.add_argument("--record", required=True, metavar="BAG", help="new bag to write")
    sid.add_argument("--fs", type=positive, default=100.0, help="frame rate, Hz")
    _add_effect(sid, "hidden from the analysis")
    sid.add_argument("--amplitude", type=positive, action="append", help="rad (repeatable)")
    sid.add_argument("--frequencies", type=int, default=20, help="number of frequencies")
    sid.add_argument("--f-min", type=positive, default=0.01, help="fraction of fs")
    sid.add_argument("--f-max", type=positive, default=0.2, help="fraction of fs")
    sid.add_argument(
        "--interaction-gain", type=positive, default=RIG.interaction_gain, help="K_I, px/rad"
    )
    sid.add_argument("--seed", type=int, default=0, help="noise seed (and the multisine's phases)")
    sid.add_argument(
        "--signal",
        choices=("stepped_sine", "multisine"),
        default="stepped_sine",
        help="stepped sines (the paper's), or a random-phase odd multisine on [f-min, f-max]",
    )
    sid.add_argument("--periods", type=int, default=2, help="multisine: measured periods")
    sid.add_argument("--realisations", type=int, default=2, help="multisine: realisations")
    sid.set_defaults(func=cmd_simulate, amplitude=None)
    _add_servo(si_sub)
