"""A shortened `vs reproduce`: the verdicts of the claims table, and the numbers behind them."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent

VERDICTS = {
    "eq1": True,
    "centroid_2d": True,  # a line at constant speed: the midpoint, to 0.07 px
    "eq2": True,
    "att20": False,  # eq. (1) gives 1.84 dB at 20 Hz, not 25
    "attenuation_speed": False,  # |cos(pi f T)|: the frequency, not the speed
    "eq3": False,  # printed sign: no integrator, a pole at -1
    "eq3_ramp_error": True,  # derived: E = z^-1 + 0.75 z^-2
    "pole_zero_compensation": False,  # pole 1 and zero -1 on the unit circle: nothing stable
    "eq4": True,
    "deadbeat_samples": True,
    "half_frame_delay": True,  # the ideal delay: same phase, 0 dB (on ZOH motion: identical)
    "delay_correction": True,  # 'measurement errors': nothing to disagree with
    "deadbeat_fastest": True,
    "fig6": True,
    "ident_independent": True,  # from 0.1 rad up; a small amplitude meets the quantisation
    "fig10": True,
    "fig10_overshoot": True,  # < 0.1 s, with 75 % image and 150 % arm overshoot
    "fig10_threshold": True,
    "limit_cycle": True,  # dead zone 0.5: the arm hunts without the threshold, rests with it
    "fig11": True,
    "fig12": True,
    "fig12_dead_zone": False,  # the dead zone stills the arm at N = 10
    "rst_limit_cycle": True,  # N = 1 hunts, N = 10 does not
    "rst_no_camera": False,  # a slow RST tolerates the missing half frame
    "rst_no_camera_literal": True,  # omega_n T = 10 literally: radius 1.122
    "rst_period_2pi": False,  # 2 pi / omega_n = 10 T: 20 ms, radius 0.765
    "omega_n_T": False,  # literal reading contradicts 'higher is slower'
    "deadbeat500": True,  # windup without anti-windup; settles with it
    "response_time_T": True,  # 3 samples: 30 ms at 100 Hz, 6 ms at 500 Hz
    "stated_delay": True,  # 1 ms alone: eq. (3)'s deadbeat at 500 Hz has radius 1.106
    "fig13_settling": True,
    "fig13_delay": False,  # a delay-free design with 1 ms: 31 %, 22 ms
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
    # the periods the identification measured (--quick: 4 for Fig. 6; 4 always for the cases)
    assert claims["fig6"]["parameters"]["periods"] == "2 settling, 4 measured"
    assert claims["ident_independent"]["parameters"]["periods"] == "2 settling, 4 measured"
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
    assert list(claims) == list(VERDICTS)  # the table's order
    second_reading(claims)
    md = (out / "claims.md").read_text()
    assert md.count("\n| ") == len(VERDICTS) + 1  # header and one row per claim
    for fig in ("fig6", "fig10_11", "fig12", "deadbeat500", "fig13_14"):
        assert (out / f"{fig}.png").stat().st_size > 20_000


def second_reading(claims: dict[str, dict]) -> None:
    """Issue 26: the rows added or changed, with the numbers the arithmetic gives."""
    # 1. nothing to disagree with; the inference kept
    assert "cannot be why 100 frames/s fits worse" in claims["delay_correction"]["why"]
    # 2. windup: both laws, and the peak command
    db = claims["deadbeat500"]["project"]
    assert "2: does not settle, 1: does not settle" in db
    assert "settles in 0.570 s at 2, settles in 1.938 s at 1" in db
    assert "20: settles in 0.008 s, 5: settles in 0.022 s, 2: settles in 0.052 s, 1: " in db
    assert "1: settles in 0.106 s" in db and "125.0 units (K = 0.2)" in db
    assert "matches this law without anti-windup" in claims["deadbeat500"]["why"]
    # 3. noise-driven hunting: none without noise, the rig's rates with its tracker's noise
    lc = claims["limit_cycle"]["project"]
    assert "no noise: 0.0 reversals/s, the command creeping to -0.500" in lc
    assert "noise of 0.021 px sd" in lc and "1.6 reversals/s (mean of 5 seeds)" in lc
    rst = claims["rst_limit_cycle"]["project"]
    assert "noise-free 0.0, 0.0, 0.0 reversals/s" in rst
    # reversal rates with noise, means of 5 seeds: 16.1 on one CPU, 15.9 on another
    rates = re.search(r"sd ([\d.]+), ([\d.]+), ([\d.]+) \(mean of 5 seeds\)", rst)
    assert rates is not None, rst
    assert [float(r) for r in rates.groups()] == pytest.approx([16.0, 1.4, 0.0], abs=0.5)
    # 4. the third reading of the natural period
    third = claims["rst_period_2pi"]["project"]
    assert "= 0.628" in third and "in 10 samples (20 ms" in third
    assert "settles in 0.020 s" in third and "pole radius 0.765" in third
    # 5. the claims that were missing
    ramp = claims["eq3_ramp_error"]["project"]
    assert "derived eq. (3) 0, 1, 0.75, 0, 0," in ramp
    assert "z^-1 + 0.75 z^-2: zero from k = 3" in ramp
    assert "a constant lag of 0.50 px" in ramp
    pz = claims["pole_zero_compensation"]["project"]
    assert "poles z = 1 (|z| 1), zeros z = -1 (|z| 1)" in pz and "B+ = 1, A+ = 1" in pz
    assert "S has roots z = -1, 0.75" in pz
    c2d = claims["centroid_2d"]["project"]
    assert "constant speed: 0.070 px from the midpoint" in c2d and "acceleration: 3.98 px" in c2d
    assert "4.11 px from its chord's midpoint" in c2d
    att = claims["attenuation_speed"]["project"]
    assert "5 Hz, 8 px (peak 251 px/s): -0.11 dB; 20 Hz, 2 px (peak 251 px/s): -1.87 dB" in att
    assert "20 Hz, 20 px (peak 2513 px/s): -1.85 dB" in att
    hf = claims["fig12_dead_zone"]["project"]
    assert "dead zone 0.05 (the rig's) 0.5/s, 0.009 px" in hf and "none: 242.5/s" in hf
    t = claims["response_time_T"]["project"]
    assert "100 Hz: 3 samples = 30 ms, peak command 25.0" in t
    assert "500 Hz: 3 samples = 6 ms, peak command 125.0" in t and "5.0 times larger" in t
    d13 = claims["fig13_delay"]["project"]
    assert "without delay 4 ms, 0 % overshoot; with 1 ms 22 ms, 31 %" in d13
    assert "under 0.33 ms (0.47 ms for 0.01 s exactly)" in d13 and "for the 1 ms: 4 ms, 0 %" in d13
    f10 = claims["fig10_overshoot"]["project"]
    assert "image 0, 1.25, 1.75, 1, 1 (overshoot 75 %)" in f10
    assert "arm 0, 2.5, 1, 1, 1 (overshoot 150 %)" in f10
    assert "image overshoot 72 %, 77 %, arm 151 %, 149 %" in f10
