"""A shortened `vs reproduce`: the verdicts of the claims table, and the numbers behind them."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

BIN = Path(sys.executable).parent

VERDICTS = {
    "eq1": True,
    "eq2": True,
    "att20": False,  # eq. (1) gives 1.84 dB at 20 Hz, not 25
    "eq3": False,  # printed sign: no integrator, a pole at -1
    "eq4": True,
    "deadbeat_samples": True,
    "half_frame_delay": True,  # the ideal delay: same phase, 0 dB (on ZOH motion: identical)
    "delay_correction": False,  # a fixed 1 ms deviates more at 200 frames/s, not less
    "deadbeat_fastest": True,
    "fig6": True,
    "ident_independent": True,  # from 0.1 rad up; a small amplitude meets the quantisation
    "fig10": True,
    "fig10_threshold": True,
    "limit_cycle": True,  # dead zone 0.5: the arm hunts without the threshold, rests with it
    "fig11": True,
    "fig12": True,
    "rst_limit_cycle": True,  # N = 1 hunts, N = 10 does not
    "rst_no_camera": False,  # a slow RST tolerates the missing half frame
    "rst_no_camera_literal": True,  # omega_n T = 10 literally: radius 1.122
    "omega_n_T": False,  # literal reading contradicts 'higher is slower'
    "deadbeat500": True,
    "stated_delay": True,  # 1 ms alone: eq. (3)'s deadbeat at 500 Hz has radius 1.106
    "fig13_settling": True,
    "fig13_overshoot": True,
    "fig14": True,
    "linear_steady_state": True,
    "linear_no_camera": False,  # the step-type deadbeat without camera is stable (0.707)
    "linear_no_camera_integrator": True,  # with an integrator (eq. 4's kind): 1.1228
    "hardware": True,  # 256 x 256, 2000 counts, the loop at 955 frames/s
}
# rows computed from the model alone or from the paper's own numbers: nothing to choose
NO_CHOICE = {"eq1", "att20", "half_frame_delay"}


def test_quick_reproduce_gives_the_expected_verdicts(tmp_path):
    out = tmp_path / "repro"
    p = subprocess.run(
        [str(BIN / "vs"), "reproduce", "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    assert "[" in p.stdout and "Fig. 6" in p.stdout  # progress is shown
    claims = {c["id"]: c for c in json.loads((out / "claims.json").read_text())}
    assert {k: c["agrees"] for k, c in claims.items()} == VERDICTS
    for c in claims.values():
        keys = {"id", "statement", "paper", "project", "agrees", "why", "parameters"}
        assert set(c) == keys and c["why"]
        # each row names what the paper does not give and the value chosen
        assert bool(c["parameters"]) == (c["id"] not in NO_CHOICE), c["id"]
    assert claims["fig11"]["parameters"]["command limit"] == "40 units"
    assert claims["fig6"]["parameters"]["amplitude"] == "0.1 rad"
    # the integrator's limit cycle and the threshold's cure (dead zone 0.5, the last 2 s)
    lc = claims["limit_cycle"]["project"]
    without = re.search(
        r"without a threshold the arm reverses ([\d.]+) times/s and travels ([\d.]+)", lc
    )
    assert without and float(without[1]) >= 0.5 and float(without[2]) >= 0.1, lc
    assert "with the 0.5 px threshold 0.0 times/s, 0.00 px" in lc
    rst = dict(re.findall(r"N = (\d+): ([\d.]+)/s", claims["rst_limit_cycle"]["project"]))
    assert float(rst["1"]) >= 5.0 and float(rst["3"]) > 0.0 and float(rst["10"]) == 0.0, rst
    hw = claims["hardware"]["project"]
    assert "sensor 256 x 256" in hw and "encoder 2000 counts" in hw and "T = 1.047 ms" in hw
    assert "settles in 0.003 s" in hw  # the deadbeat's 3 samples at 955 frames/s
    assert claims["att20"]["project"] == "1.84 dB"
    assert "1.1228" in claims["eq4"]["project"] and "1.1228" in claims["fig11"]["project"]
    assert "step target: 2 samples" in claims["deadbeat_samples"]["project"]
    assert "eq. 3 derived): 3 samples" in claims["deadbeat_samples"]["project"]
    assert "radius 0.707" in claims["linear_no_camera"]["why"]
    # each reading its own row, with the number behind it (computed independently in the issue)
    assert "1.1224 at omega_n T = 10" in claims["rst_no_camera_literal"]["project"]
    assert "unstable for omega_n T >= 1.319" in claims["rst_no_camera_literal"]["project"]
    assert "radius 1.1228" in claims["linear_no_camera_integrator"]["project"]
    # the stated 1 ms delay as a cause, beside saturation
    assert "deadbeat, 500 Hz (eq. 3 derived) 0.0000 / 1.1058" in claims["stated_delay"]["project"]
    assert "radius 1.106" in claims["deadbeat500"]["why"]
    half = claims["half_frame_delay"]["project"]
    assert "S(z) -1.84 dB, -36.0 deg" in half and "0.00 dB, -36.0 deg" in half
    assert "(velocity held over each frame) -1.84 dB, -36.0 deg" in half  # identical on ZOH
    assert "-7.2 deg at 20 Hz" in claims["delay_correction"]["project"]
    assert "-14.4 deg at 40 Hz" in claims["delay_correction"]["project"]
    ident = {
        float(a): float(g)
        for a, g in re.findall(r"([\d.]+) rad: ([\d.]+) dB", claims["ident_independent"]["project"])
    }
    assert ident[0.03] > 3 * ident[0.3]  # quantisation weighs more at a small amplitude
    fast = claims["deadbeat_fastest"]["project"]
    assert (
        "RST N = 10: 0.5" in fast
        and "RST N = 1: 4.9" in fast
        and "deadbeat (eq. 3 derived): 25.0" in fast
    )
    md = (out / "claims.md").read_text()
    assert md.count("\n| ") == len(VERDICTS) + 1  # header and one row per claim
    for fig in ("fig6", "fig10_11", "fig12", "deadbeat500", "fig13_14"):
        assert (out / f"{fig}.png").stat().st_size > 20_000
