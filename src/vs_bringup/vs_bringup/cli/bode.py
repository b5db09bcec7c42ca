"""The `vs bode` verb: a model's camera and motor frequency responses."""

from __future__ import annotations

import argparse

import numpy as np

from .common import add_model_args, model_from_args, positive, write_json


def cmd_bode(args: argparse.Namespace) -> int:
    model = model_from_args(args)
    f = np.array(args.freq) if args.freq else np.linspace(0.01, 0.2, 20) * model.frame_rate
    cam_g, cam_p = model.camera().bode(f)
    mot_g, mot_p = model.motor().bode(f)
    data = {
        "model": model.describe(),
        "fs": model.frame_rate,
        "camera": [
            {"f_hz": float(a), "gain_db": float(b), "phase_deg": float(c)}
            for a, b, c in zip(f, cam_g, cam_p)
        ],
        "motor": [
            {"f_hz": float(a), "gain_db": float(b), "phase_deg": float(c)}
            for a, b, c in zip(f, mot_g, mot_p)
        ],
    }
    if args.json != "-":
        print(f"camera (encoder -> centroid / K_I) of {model.describe()}")
        print("   f_hz   gain_db  phase_deg")
        for a, b, c in zip(f, cam_g, cam_p):
            print(f"{a:7.2f} {b:9.3f} {c:10.2f}")
    write_json(data, args.json)
    return 0


def add(sub: argparse._SubParsersAction) -> None:
    """The `vs bode` verb's part of the parser."""
    b = sub.add_parser("bode", help="frequency responses of a model's camera and motor")
    add_model_args(b)
    b.add_argument("--freq", type=positive, nargs="+", help="frequencies, Hz")
    b.add_argument("--json", metavar="FILE", help="write JSON ('-' for stdout)")
    b.set_defaults(func=cmd_bode)
