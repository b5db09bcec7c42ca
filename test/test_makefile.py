"""The Makefile's set-up as a new user meets it: the browser is the report test's alone, and
where none can be had without root, `make test` stops with one line saying how to get one."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MAKE = shutil.which("make") or "make"


def browser(tmp_path: Path, **env: str) -> subprocess.CompletedProcess:
    """`make browser` on a PATH with a shell but no browser and no apt (Fedora, macOS)."""
    bin_ = tmp_path / "bin"
    bin_.mkdir(exist_ok=True)
    for tool in ("sh", "bash", "id"):
        (bin_ / tool).symlink_to(shutil.which(tool) or tool)
    return subprocess.run(
        [MAKE, "-s", "-C", str(REPO), "browser", "BROWSERS=no-such-browser"],
        env={"PATH": str(bin_), **env},
        capture_output=True,
        text=True,
        timeout=60,
    )


def test_without_a_browser_or_apt_make_test_says_how_to_get_one(tmp_path):
    p = browser(tmp_path)
    assert p.returncode != 0
    lines = [ln for ln in p.stdout.splitlines() if ln.strip()]
    assert len(lines) == 1 and "needs a headless Chromium" in lines[0], p.stdout
    assert "CHROMIUM=" in lines[0] and "apt install chromium" in lines[0]


def test_a_browser_given_as_CHROMIUM_is_used(tmp_path):
    assert browser(tmp_path, CHROMIUM=shutil.which("true")).returncode == 0


def test_the_demo_does_not_need_the_browser():
    text = (REPO / "Makefile").read_text()
    demo = next(ln for ln in text.splitlines() if ln.startswith("demo:"))
    assert "browser" not in demo and "chromium" not in text.split("demo:")[1].split("\n\n")[0]
