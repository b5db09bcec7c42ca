"""What every verb of the `vs` command shares: usage errors, argument types, the model options,
JSON output."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import NoReturn

import numpy as np

from vs_model.effects import parse_effect
from vs_model.loop import LoopModel
from vs_model.modelfile import load


class UsageError(Exception):
    """Bad command-line input (exit status 2)."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are UsageError (one line, exit status 2)."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def positive(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not (np.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return v


def add_model_args(p: argparse.ArgumentParser) -> None:
    """--model, --fs, --gain, --add."""
    p.add_argument(
        "--model", default="paper", help="model file or built-in (paper, paper-no-camera)"
    )
    p.add_argument("--fs", type=positive, help="frame rate, Hz (overrides the model file)")
    p.add_argument(
        "--gain", type=positive, help="loop gain K = T K_M K_I, pixels per unit command per frame"
    )
    p.add_argument(
        "--add",
        action="append",
        default=[],
        metavar="EFFECT[:NAME=VALUE,...]",
        help="add an effect to the model (repeatable)",
    )


def model_from_args(args: argparse.Namespace, model: str | None = None) -> LoopModel:
    """The model the arguments describe."""
    m = load(model or args.model, args.fs)
    for spec in args.add:
        m = m.with_effect(parse_effect(spec))
    return m.with_loop_gain(args.gain) if args.gain else m


def write_json(data: object, dest: str | None) -> None:
    """Write JSON to a file, or to stdout for '-'."""
    if dest is None:
        return
    text = json.dumps(data, indent=2)
    if dest == "-":
        print(text)
    else:
        Path(dest).write_text(text + "\n")
