"""The claims table: claims.json (one object per claim) and claims.md."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from .claim import Claim

HEADER = (
    "| id | statement | paper | project | agrees | why | parameters the paper does not "
    "give (chosen) |"
)


def _cell(value: object) -> str:
    return str(value).replace("|", "/")


def markdown(claims: Sequence[Claim]) -> str:
    """claims.md: one table row per claim."""
    lines = [
        "# The paper's claims, checked in the simulator",
        "",
        HEADER,
        "|---|---|---|---|---|---|---|",
    ]
    for c in claims:
        cells = [_cell(v) for v in (c.id, c.statement, c.paper, c.project)]
        chosen = "; ".join(f"{k} {v}" for k, v in c.parameters.items()) or "none"
        lines.append(
            "| "
            + " | ".join(cells)
            + f" | {'yes' if c.agrees else 'no'} | {_cell(c.why)} | {_cell(chosen)} |"
        )
    return "\n".join(lines) + "\n"


def write(out: Path, claims: Sequence[Claim]) -> None:
    """Write out/claims.json and out/claims.md."""
    (out / "claims.json").write_text(json.dumps([c.as_dict() for c in claims], indent=2) + "\n")
    (out / "claims.md").write_text(markdown(claims))
