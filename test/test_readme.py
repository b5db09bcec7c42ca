"""The README's command blocks, run as a user pastes them: every ```console block in order, in
one fresh directory (with the clone's .venv and docs/ beside it, as in a clone), and each
output line the README quotes found in what the command printed, its numbers within the
block's tolerance.

Block conventions (docs/architecture.md, "README blocks"): `$ ` starts a command (a trailing
backslash continues it); every other line is quoted output, `...` skips lines; an HTML comment
`<!-- readme: rel=R -->` just before a block lets its numbers differ by the fraction R (the
default 0: equal at the printed precision, for deterministic runs); `<!-- readme: skip -->`
leaves a block unrun (the two make commands, which are the suite itself)."""

from __future__ import annotations

import os
import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


@dataclass
class Command:
    line: str
    quoted: list[str] = field(default_factory=list)


@dataclass
class Block:
    start: int  # line number in the README
    commands: list[Command]
    rel: float = 0.0
    skip: bool = False


def blocks(text: str) -> list[Block]:
    """The ```console blocks of `text`, with their tolerance comments."""
    out: list[Block] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        if lines[i].strip() != "```console":
            i += 1
            continue
        before = lines[i - 1] if i else ""
        opts = re.match(r"<!-- readme: (.*) -->", before.strip())
        block = Block(i + 1, [])
        for opt in (opts.group(1).split(",") if opts else []):
            key, _, value = opt.strip().partition("=")
            if key == "skip":
                block.skip = True
            elif key == "rel":
                block.rel = float(value)
        i += 1
        while lines[i].strip() != "```":
            line = lines[i]
            if line.startswith("$ "):
                cmd = line[2:]
                while cmd.endswith("\\"):
                    i += 1
                    cmd = cmd[:-1] + " " + lines[i].strip()
                block.commands.append(Command(cmd))
            elif block.commands:
                block.commands[-1].quoted.append(line)
            i += 1
        out.append(block)
        i += 1
    return out


def pattern(quoted: str) -> tuple[re.Pattern, list[str]]:
    """A regex matching the quoted line with any numbers in place of its numbers, and them."""
    parts, numbers, pos = [], [], 0
    quoted = quoted.strip()
    for m in NUMBER.finditer(quoted):
        parts.append(re.escape(quoted[pos : m.start()]))
        parts.append(f"({NUMBER.pattern})")
        numbers.append(m.group())
        pos = m.end()
    parts.append(re.escape(quoted[pos:]))
    body = re.sub(r"(\\ )+", r"\\s+", "".join(parts))
    return re.compile(body), numbers


def close(got: str, want: str, rel: float) -> bool:
    """`got` equals `want` at `want`'s printed precision, or within the fraction `rel`."""
    decimals = len(want.split(".")[1].split("e")[0]) if "." in want else 0
    scale = 10.0 ** int(want.split("e")[1]) if "e" in want else 1.0
    tol = 0.5 * 10.0**-decimals * scale + rel * abs(float(want))
    return abs(float(got) - float(want)) <= tol * (1 + 1e-9)


def check(output: str, quoted: list[str], rel: float) -> list[str]:
    """The quoted lines not found in `output`, in order, each with the nearest printed line."""
    printed = [ln.strip() for ln in output.splitlines()]
    missing, at = [], 0
    for q in quoted:
        if q.strip() in ("", "..."):
            continue
        regex, want = pattern(q)
        for k in range(at, len(printed)):
            m = regex.fullmatch(printed[k])
            if m and all(close(g, w, rel) for g, w in zip(m.groups(), want)):
                at = k + 1
                break
        else:
            near = [p for p in printed if regex.fullmatch(p)]
            missing.append(f"{q.strip()!r} (printed: {near[:2] or 'no such line'})")
    return missing


def test_the_checker_finds_numbers_within_their_precision():
    """check() returns what it did not find: [] when every quoted line was printed."""
    assert not check("camera error 0.1064\n", ["camera error 0.106"], 0.0)
    assert check("camera error 0.1066\n", ["camera error 0.106"], 0.0)
    assert not check("settles in 31 ms\n", ["settles in 30 ms"], 0.05)
    assert check("settles in 40 ms\n", ["settles in 30 ms"], 0.05)
    assert check("a\nb\n", ["b", "a"], 0.0)  # in the order quoted
    assert not check("a\nx\nb\n", ["a", "...", "b"], 0.0)
    assert check("x = 1.5e-05\n", ["x = 1.54e-05"], 0.0)
    assert check("servo: 121 frames\n", ["servo: 121 frames, 121 commands"], 0.0)


README_BLOCKS = [b for b in blocks((REPO / "README.md").read_text()) if not b.skip]


def test_the_readme_has_runnable_blocks():
    assert len(README_BLOCKS) >= 5
    assert all(b.commands for b in README_BLOCKS)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    """A fresh directory as a clone's root: its .venv and docs/ linked in."""
    d = tmp_path_factory.mktemp("readme")
    for name in (".venv", "docs"):
        (d / name).symlink_to(REPO / name)
    return d


@pytest.mark.parametrize("block", README_BLOCKS, ids=lambda b: f"line{b.start}")
def test_each_readme_block_runs_as_pasted_and_prints_what_it_quotes(block, workdir, ros_domain):
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    for cmd in block.commands:
        p = subprocess.run(
            ["bash", "-c", cmd.line],
            cwd=workdir,
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        out = p.stdout + p.stderr
        where = f"README line {block.start}: `{cmd.line}`"
        assert p.returncode == 0, f"{where} exited {p.returncode}\n{out}"
        missing = check(out, cmd.quoted, block.rel)
        assert not missing, f"{where}:\n" + "\n".join(missing)
