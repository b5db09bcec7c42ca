"""`vs analyze` on bags written by the offline rig: the user's workflow from the command line,
the report in a real browser, and what each bad bag gets."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vs_control.identification import SteppedSine
from vs_experiments.offline import IdentRun, sim_model, simulate_ident, write_bag

BIN = Path(sys.executable).parent


def vs(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "vs"), *argv], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def short_run() -> IdentRun:
    return simulate_ident(sim_model(100.0), SteppedSine(100.0, (2.0, 5.0, 8.0)))


def test_simulate_diagnose_write_model_compare(tmp_path):
    bag = tmp_path / "ident"
    p = vs("simulate", "ident", "--record", str(bag), "--effect", "delay:seconds=0.0013")
    assert p.returncode == 0, p.stderr
    improved = tmp_path / "improved.yaml"
    p = vs("analyze", "diagnose", str(bag), "--write-model", str(improved), "--json", "-")
    assert p.returncode == 0, p.stderr
    result = json.loads(p.stdout)
    assert result["candidates"][0]["effect"] == "delay"
    assert result["candidates"][0]["params"]["seconds"] == pytest.approx(0.0013, rel=0.1)
    # the improved model file, compared side by side with the paper model
    p = vs("analyze", "compare", str(bag), "--model", str(improved))
    assert p.returncode == 0, p.stderr
    row = re.search(r"^camera\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)x", p.stdout, re.M)
    assert row, p.stdout
    before, after, ratio = map(float, row.groups())
    assert before > 0.08 and after < before / 5 and ratio > 5
    assert vs("simulate", "ident", "--record", str(bag)).returncode == 2  # never overwrites


BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")  # Makefile


def test_report_renders_in_headless_chromium(tmp_path):
    import os

    chromium = os.environ.get("CHROMIUM") or next(filter(None, map(shutil.which, BROWSERS)), None)
    assert chromium, "no headless Chromium: `make test` says how to get one (or set CHROMIUM)"
    bag = tmp_path / "ident"
    assert (
        vs(
            "simulate",
            "ident",
            "--record",
            str(bag),
            "--effect",
            "motor_lag:tau=0.003",
            "--frequencies",
            "8",
        ).returncode
        == 0
    )
    report = tmp_path / "report"
    p = vs("analyze", "diagnose", str(bag), "--report", str(report))
    assert p.returncode == 0, p.stderr
    for name in ("bode_camera", "bode_motor", "error_bode", "overlay"):
        assert (report / f"{name}.png").stat().st_size > 10_000
    dom = subprocess.run(
        [
            chromium,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={tmp_path / 'chromium'}",
            "--virtual-time-budget=5000",
            "--dump-dom",
            (report / "report.html").as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    ).stdout
    assert 'data-images-ok="4"' in dom  # all four figures decoded by the browser
    assert '<span id="verdict">explained</span>' in dom and "motor_lag" in dom


def test_bad_bags_get_one_line_errors(tmp_path, short_run):
    run = short_run
    flat = IdentRun(
        run.stamp, run.reference * 0, run.encoder * 0, run.command * 0, run.centroid * 0 + 100
    )
    write_bag(flat, tmp_path / "flat")
    empty = IdentRun(
        *(x[:0] for x in (run.stamp, run.reference, run.encoder, run.command, run.centroid))
    )
    write_bag(empty, tmp_path / "empty")
    write_bag(run, tmp_path / "full")
    for name in ("truncated", "corrupt"):
        shutil.copytree(tmp_path / "full", tmp_path / name)
    f = next((tmp_path / "truncated").glob("*.mcap"))
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    f = next((tmp_path / "corrupt").glob("*.mcap"))
    b = bytearray(f.read_bytes())
    b[len(b) // 3 : len(b) // 3 + 2000] = bytes(2000)
    f.write_bytes(bytes(b))
    expected = {
        "flat": "no sinusoidal excitation found",
        "empty": "the bag has no /actuator/encoder messages",
        "truncated": "cannot open bag",
        "corrupt": "is corrupt: read",
        "missing": "no bag at",
    }
    for name, message in expected.items():
        for verb in ("compare", "diagnose"):
            p = vs("analyze", verb, str(tmp_path / name))
            assert p.returncode == 2, (name, p.stdout, p.stderr)
            assert message in p.stderr and "Traceback" not in p.stderr, (name, p.stderr)
            assert len(p.stderr.strip().splitlines()) == 1
    p = vs("analyze", "compare", str(tmp_path / "full"), "--encoder-topic", "/rig/joint")
    assert p.returncode == 2 and "no /rig/joint messages" in p.stderr


def test_lost_marker_and_short_topics_are_warnings(tmp_path, short_run):
    run = short_run
    lost = IdentRun(
        *(x.copy() for x in (run.stamp, run.reference, run.encoder, run.command, run.centroid))
    )
    lost.centroid[300:400] = np.nan
    write_bag(lost, tmp_path / "lost")
    p = vs("analyze", "compare", str(tmp_path / "lost"), "--json", "-")
    assert p.returncode == 0
    assert "100 centroids are NaN (marker lost)" in p.stderr
    assert len(json.loads(p.stdout)["camera"]["points"]) == 3  # the rest still measured


def test_other_topic_names_and_a_recorder_that_lost_the_end(tmp_path, short_run):
    run = short_run
    cut = IdentRun(
        *(x.copy() for x in (run.stamp, run.reference, run.encoder, run.command, run.centroid))
    )
    cut.centroid[-87:] = np.nan  # the centroid topic stops 0.87 s before the others (8 Hz)
    names = {
        "encoder": "/rig/joint",
        "centroid": "/vision/marker",
        "command": "/rig/cmd",
        "reference": "/rig/ref",
    }
    write_bag(cut, tmp_path / "other", topics=names, skip_nan=True)
    p = vs("analyze", "compare", str(tmp_path / "other"), "--json", "-")
    assert p.returncode == 2 and "no /actuator/encoder messages" in p.stderr
    p = vs(
        "analyze",
        "compare",
        str(tmp_path / "other"),
        "--encoder-topic",
        "/rig/joint",
        "--centroid-topic",
        "/vision/marker",
        "--command-topic",
        "/rig/cmd",
        "--reference-topic",
        "/rig/ref",
        "--json",
        "-",
    )
    assert p.returncode == 0, p.stderr
    assert "topics have different lengths (encoder 577, centroid 490, command 577)" in p.stderr
    data = json.loads(p.stdout)
    assert data["excitation"] == "/rig/ref"
    assert [round(pt["f_hz"]) for pt in data["camera"]["points"]] == [2, 5]  # 8 Hz was cut
    assert len(data["motor"]["points"]) == 3
