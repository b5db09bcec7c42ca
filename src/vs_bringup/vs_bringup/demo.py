"""`make demo`: the camera model, the paper's controllers, and the simulated visual loop.

1. Model and design: the camera's Bode table, the paper's controllers in a discrete loop
   simulation (DIR/camera_bode.png, DIR/step_responses.png).
2. The node graph: sim, tracker, controller, actuator and recorder as separate processes, in
   lockstep, recorded to MCAP bags and measured from them: deadbeat with and without the camera
   model at 100 frames/s (Fig. 10 and 11), RST with an integrator at 500 frames/s (Fig. 12),
   then the 100 and 500 frames/s loops and the RST at 1000 frames/s on the live clock
   (DIR/servo_steps.png). The demo runs on its own DDS domain (VS_DEMO_DOMAIN, default 87),
   localhost only, so it never talks to a robot on the network or on the default domain.
3. The discrepancy workflow: `vs launch ident` with a transport delay hidden in the sim, recorded,
   compared with the paper model, diagnosed (DIR/report/report.html), the improved model written
   (DIR/improved.yaml) and the error before and after printed.
Everything measured goes to DIR/summary.json.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vs_common import topics as T
from vs_control.design import DesignRequest, design, poles_json
from vs_control.loop_simulation import ControlLaw, LoopRun, simulate, step_metrics, steps
from vs_control.paper import printed_eq3
from vs_model.effects import ExposureAveraging, TransportDelay
from vs_model.modelfile import builtin

from .demo_health import run_health

if TYPE_CHECKING:  # matplotlib and the bag reading are imported where they are used
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from vs_bags.reader import Series
    from vs_experiments.servo_report import ServoReport

STEPS_PX = [(0.1, 20.0), (0.6, -10.0)]  # two steps in the image: (time s, pixels)


def _bode_table(fs: float) -> list[dict[str, float]]:
    model = builtin("paper", fs)
    f = np.arange(1, 21) * fs / 100.0
    g, p = model.camera().bode(f)
    return [
        {"f_hz": float(a), "gain_db": float(b), "phase_deg": float(c)} for a, b, c in zip(f, g, p)
    ]


def _plot_bode(path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_g, ax_p) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for fs, style in ((100.0, "-"), (200.0, "--")):
        base = builtin("paper", fs)
        f = np.linspace(0.5, fs / 2 * 0.999, 400)
        variants = [
            (f"eq. (1), {fs:g} frames/s", base),
            (f"exposure 0.5 T, {fs:g} frames/s", base.with_effect(ExposureAveraging(fraction=0.5))),
            (
                f"eq. (1) + 1 ms delay, {fs:g} frames/s",
                base.with_effect(TransportDelay(seconds=1e-3)),
            ),
        ]
        for (label, m), color in zip(variants, ("C0", "C1", "C2")):
            g, p = m.camera().bode(f)
            ax_g.plot(f, g, style, color=color, label=label)
            ax_p.plot(f, p, style, color=color)
        pts = np.arange(1, 21) * fs / 100.0
        g, p = base.camera().bode(pts)
        ax_g.plot(pts, g, "x", color="k", ms=4)
        ax_p.plot(pts, p, "x", color="k", ms=4)
    ax_g.set_ylabel("gain, dB")
    ax_p.set_ylabel("phase, deg")
    ax_p.set_xlabel("frequency, Hz")
    ax_g.set_title("Camera model, encoder to centroid (x: the paper's Fig. 6 frequencies)")
    ax_g.legend(fontsize=7, ncol=2)
    for ax in (ax_g, ax_p):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _loops() -> tuple[list[dict[str, Any]], list[tuple[str, LoopRun]]]:
    """Simulated image-space step responses of the paper's controllers."""
    cases = []
    cam100 = builtin("paper", 100.0).with_loop_gain(1.0)
    nocam100 = builtin("paper-no-camera", 100.0).with_loop_gain(1.0)
    ramp = DesignRequest("deadbeat", reference="ramp")
    cases.append(
        ("deadbeat with camera model (eq. 3 derived), 100 Hz", cam100, design(cam100, ramp), 0.0)
    )
    cases.append(
        ("deadbeat without camera model (eq. 4), 100 Hz", cam100, design(nocam100, ramp), 0.0)
    )
    cases.append(("eq. 3 as printed, 100 Hz", cam100, printed_eq3(1.0, cam100.period), 0.0))
    cam500 = builtin("paper", 500.0).with_loop_gain(1.0)
    cases.append(
        (
            "RST N=10 with integrator, 500 Hz",
            cam500,
            design(cam500, DesignRequest("rst", integrator=True)),
            0.0,
        )
    )
    rows, runs = [], []
    for label, plant_model, controller, thr in cases:
        fs = plant_model.frame_rate
        ref = steps(round(1.1 * fs), [(round(t * fs), v) for t, v in STEPS_PX])
        encoder_px = plant_model.motor() * plant_model.small_signal_interaction()
        run = simulate(
            plant_model.plant(),
            ControlLaw(controller, thr),
            ref,
            saturation=200.0,
            extra={"encoder": encoder_px},
        )
        metrics = step_metrics(run)
        rows.append(
            {
                "case": label,
                "stable": controller.is_stable(plant_model.plant()),
                "max_pole_radius": max(
                    p["abs"] for p in poles_json(controller.poles(plant_model.plant()))
                ),
                "settling_s": [m.settling_time for m in metrics],
                "overshoot_percent": [round(m.overshoot_percent, 1) for m in metrics],
            }
        )
        runs.append((label, run))
    return rows, runs


STEP_YLIM = 60.0  # px: the y-range of each step-response panel (a diverging loop's is clipped)


def _clip_note(lo: float, hi: float, series: dict[str, np.ndarray], diverges: bool = False) -> str:
    """'' when every series lies within [lo, hi] (NaN ignored); otherwise what the panel
    leaves out: 'clipped at +-60 px: centroid up to 3.2e+03 px, arm up to 75 px' (a symmetric
    range), 'clipped at 102.5 to 162.5 px: centroid 0 to 255 px' (any other); `diverges`
    (an unstable loop): 'clipped at +-60 px: diverges, centroid up to ...'."""
    out = []
    for name, x in series.items():
        x = np.asarray(x, dtype=float)
        x = x[np.isfinite(x)]
        if not x.size or (x.min() >= lo and x.max() <= hi):
            continue
        if lo == -hi:
            out.append(f"{name} up to {np.abs(x).max():.3g} px")
        else:
            out.append(f"{name} {x.min():.4g} to {x.max():.4g} px")
    if not out:
        return ""
    where = f"\u00b1{hi:g} px" if lo == -hi else f"{lo:.4g} to {hi:.4g} px"
    return f"clipped at {where}: " + ("diverges, " if diverges else "") + ", ".join(out)


def _steps_figure(runs: list[tuple[str, LoopRun]], stable: list[bool] | None = None) -> Figure:
    """One panel per loop: reference, centroid and arm position (px), each panel with its own
    legend (to its right: the constrained layout keeps it in the figure) and, where a signal
    leaves the +-STEP_YLIM range, the title saying so ('diverges' for an unstable loop)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        len(runs), 1, figsize=(10, 2.4 * len(runs)), squeeze=False, layout="constrained"
    )
    lim = STEP_YLIM
    for i, (ax, (label, run)) in enumerate(zip(axes[:, 0], runs)):
        ax.plot(run.time, run.reference, "k--", lw=1, label="reference")
        y = np.clip(run.output, -lim, lim)
        ax.plot(run.time, y, "C0", drawstyle="steps-post", label="centroid (camera)")
        enc = np.clip(run.extra["encoder"], -lim, lim)
        ax.plot(
            run.time,
            enc,
            "C3",
            lw=0.8,
            alpha=0.7,
            drawstyle="steps-post",
            label="arm position x K_I (encoder)",
        )
        ax.set_ylim(-lim, lim)
        diverges = stable is not None and not stable[i]
        note = _clip_note(
            -lim, lim, {"centroid": run.output, "arm": run.extra["encoder"]}, diverges
        )
        ax.set_title(label + (f"\n{note}" if note else ""), fontsize=9)
        ax.set_ylabel("pixels")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    axes[-1, 0].set_xlabel("time, s")
    return fig


def _plot_steps(
    path: Path, runs: list[tuple[str, LoopRun]], stable: list[bool] | None = None
) -> None:
    import matplotlib.pyplot as plt

    fig = _steps_figure(runs, stable)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _servo_title(label: str, rep: ServoReport, clipped: str = "") -> str:
    """A servo panel's title: the run; each step named ('step 1: 127.5 -> 137.5 px, settles
    in 30 ms; step 2: ...'); on live runs the image-to-command hop at the actuator; and what
    the y-range clips, if anything."""
    steps = "; ".join(st.named(n + 1) for n, st in enumerate(rep.steps)) or "no step"
    lines = [label, steps]
    # live runs (wall-clock stamps): the hop as the actuator measured it (the recorder,
    # below the loop, lags); lockstep's computation takes no time
    hop = rep.node_hops_ms().get("command received (actuator)")
    if hop and rep.latency_ms:
        lines.append(f"image to command at the actuator p50 {hop[0]:.1f} ms, p99 {hop[1]:.1f} ms")
    if clipped:
        lines.append(clipped)
    return "\n".join(lines)


def _servo_panel(ax: Axes, label: str, rep: ServoReport, c: Series, r: Series) -> None:
    """One run of servo_steps.png: the reference in force and the tracked centroid (Series
    from the bag), 25 px around the reference's range, with its own legend and title."""
    t0 = c.stamp[0]
    # the reference in force: each value holds from its stamp to the next (and the end)
    ax.step(
        np.append(r.stamp - t0, c.stamp[-1] - t0),
        np.append(r.value, r.value[-1]),
        "k--",
        where="post",
        lw=1,
        label="reference",
    )
    ax.plot(c.stamp - t0, c.value, "C0", drawstyle="steps-post", label="centroid (tracked)")
    lo, hi = np.nanmin(r.value) - 25, np.nanmax(r.value) + 25
    ax.set_ylim(lo, hi)
    ax.set_title(_servo_title(label, rep, _clip_note(lo, hi, {"centroid": c.value})), fontsize=8)
    ax.set_ylabel("pixels")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)


SERVO_RUNS = [  # (label, frame rate, clock, --set)
    ("deadbeat with camera model, 100 Hz, lockstep (Fig. 10)", 100.0, "lockstep", []),
    (
        "deadbeat without camera model, 100 Hz, lockstep (Fig. 11)",
        100.0,
        "lockstep",
        [
            "controller.model=paper-no-camera",
            "actuator.command_limit=40.0",
            "actuator.position_min=-0.6",
            "actuator.position_max=0.6",
        ],
    ),
    (
        "RST N=10 with integrator, 500 Hz, lockstep (Fig. 12)",
        500.0,
        "lockstep",
        ["controller.kind=rst", "controller.integrator=true"],
    ),
    # the same loops on the live clock: the actuator applies each command a fixed actuation
    # delay after its image's instant, and the controller is designed for that delay
    (
        "deadbeat with camera model, 100 Hz, LIVE clock (10 ms actuation delay)",
        100.0,
        "realtime",
        [],
    ),
    (
        "RST N=10 with integrator, 500 Hz, LIVE clock (6 ms actuation delay)",
        500.0,
        "realtime",
        ["controller.kind=rst", "controller.integrator=true"],
    ),
    (  # the paper's camera ran at 955 frames/s
        "RST N=10 with integrator, 1000 Hz, LIVE clock (6 ms actuation delay)",
        1000.0,
        "realtime",
        ["controller.kind=rst", "controller.integrator=true"],
    ),
]
SERVO_DURATION = 1.2  # s of each run


def _servo_graph(out: Path) -> list[dict[str, Any]]:
    """Run the simulated loop as a node graph, lockstep and live, and measure each run from
    its bag."""
    import os
    import shutil

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vs_bags.reader import read_series
    from vs_experiments.servo_report import servo_report

    from .launch import build_graph, launch

    os.environ["ROS_DOMAIN_ID"] = os.environ.get("VS_DEMO_DOMAIN", "87")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rows = []
    fig, axes = plt.subplots(
        len(SERVO_RUNS), 1, figsize=(10, 2.8 * len(SERVO_RUNS)), layout="constrained"
    )
    for ax, (i, (label, fs, clock, sets)) in zip(axes, enumerate(SERVO_RUNS)):
        bag = out / f"servo_bag_{i}"
        shutil.rmtree(bag, ignore_errors=True)
        nodes = build_graph("servo", True, clock, fs, SERVO_DURATION, str(bag), sets)
        code = launch(nodes, SERVO_DURATION, out / f"servo_logs_{i}", quiet=True)
        if not (bag.exists() and list(bag.glob("*.mcap"))):
            print(f"\n{label}: the graph did not run (exit {code}); see {out}/servo_logs_{i}")
            rows.append({"case": label, "exit": code, "frames": 0})
            ax.set_title(f"{label}\nthe graph did not run (exit {code})", fontsize=8)
            continue
        rep = servo_report(str(bag))
        print(f"\n{label}  (exit {code}, bag {bag})\n{rep.text()}")
        rows.append({"case": label, "clock": clock, "exit": code, **rep.to_json()})
        d = read_series(
            bag, {T.CENTROID.absolute: "point.x", T.REFERENCE_ACTIVE.absolute: "point.x"}
        )
        c, r = d[T.CENTROID.absolute], d[T.REFERENCE_ACTIVE.absolute]
        if not len(c) or not np.isfinite(r.value).any():
            what = "no frame" if not len(c) else "no reference"
            ax.set_title(f"{label}\n{what} recorded (exit {code}): nothing to show", fontsize=8)
            continue
        _servo_panel(ax, label, rep, c, r)
    axes[-1].set_xlabel("time from the first frame, s")
    fig.savefig(out / "servo_steps.png", dpi=100)
    plt.close(fig)
    return rows


HIDDEN = "delay:seconds=0.0013"  # switched on in the sim; the analysis is not told


def _discrepancy(out: Path) -> dict[str, Any]:
    """Identification on the graph with a hidden effect, then compare, diagnose, improve."""
    import shutil

    from vs_analysis.compare import compare, measure
    from vs_analysis.diagnose import diagnose
    from vs_analysis.report import write_report
    from vs_model.modelfile import save

    from .experiment import launch_experiment
    from .launch import build_graph, launch

    bag = out / "ident_bag"
    shutil.rmtree(bag, ignore_errors=True)
    sets = [f"sim.effects=['{HIDDEN}']", "ident.frequencies=12"]  # and the rig's encoder
    nodes = build_graph("ident", True, "lockstep", 100.0, 0.0, str(bag), sets)
    code, _, _ = launch_experiment(  # started through its service, as a stack would
        "ident", lambda: launch(nodes, 0.0, out / "ident_logs", quiet=True)
    )
    if code != 0 or not bag.exists():
        raise RuntimeError(f"the identification graph failed (exit {code}): see {out}/ident_logs")
    m = measure(bag)
    paper = builtin("paper", m.fs)
    result = diagnose(m, paper, progress=lambda t: print(f"  {t}"))
    improved = result.improved
    save(improved, out / "improved.yaml")
    before, after = compare(m, paper), compare(m, improved)
    page = write_report(out / "report", str(bag), m, paper, improved, result)
    print(f"recorded {bag}: {len(m.camera)} frequencies, {m.drops} frames missing")
    best = result.candidates[0] if result.candidates else None
    if best:
        params = ", ".join(f"{k}={v:.4g}" for k, v in best.params.items())
        print(f"diagnosis: {best.effect} ({params}); explained: {result.explained}")
    print(result.explanation)
    print(f"{'error':8s} {'before (paper)':>15s} {'after (' + improved.name + ')':>22s}")
    for path in ("camera", "motor"):
        b, a = before[path]["error"], after[path]["error"]
        print(f"{path:8s} {b:15.4f} {a:22.4f}   ({b / a:.1f}x lower)")
    print(f"improved model: {out / 'improved.yaml'}; report: {page}")
    return {
        "hidden": HIDDEN,
        "diagnosis": best.to_json() if best else None,
        "explained": result.explained,
        "error_before": {p: before[p]["error"] for p in ("camera", "motor")},
        "error_after": {p: after[p]["error"] for p in ("camera", "motor")},
    }


MULTISINE_HIDDEN = "asymmetric_gain:ratio=0.7"  # a direction-dependent gain, not told


def _multisine(out: Path) -> dict[str, Any]:
    """A multisine identification on the graph (200 frames/s) with an asymmetric gain hidden:
    the distortion levels, the diagnosis, the report with the output spectrum."""
    import shutil

    from vs_analysis.compare import measure
    from vs_analysis.diagnose import diagnose
    from vs_analysis.report import write_report

    from .experiment import launch_experiment
    from .launch import build_graph, launch

    bag = out / "multisine_bag"
    shutil.rmtree(bag, ignore_errors=True)
    sets = [f"sim.effects=['{MULTISINE_HIDDEN}']", "ident.signal=multisine"]
    nodes = build_graph("ident", True, "lockstep", 200.0, 0.0, str(bag), sets)
    code, _, _ = launch_experiment(
        "ident", lambda: launch(nodes, 0.0, out / "multisine_logs", quiet=True)
    )
    if code != 0 or not bag.exists():
        raise RuntimeError(f"the multisine graph failed (exit {code}): see {out}/multisine_logs")
    m = measure(bag)
    paper = builtin("paper", m.fs)
    result = diagnose(m, paper)
    page = write_report(out / "multisine_report", str(bag), m, paper, result.improved, result)
    frames = int(np.count_nonzero(np.isfinite(m.encoder)))
    print(f"recorded {bag}: {len(m.camera)} lines, {frames} frames")
    for path, b in m.bla.items():
        print(
            f"  {path}: {b.verdict}: even lines {b.level_excited_db - b.level_even_db:.1f} dB"
            f" and odd detection lines {b.level_excited_db - b.level_odd_db:.1f} dB below the"
            f" excited lines, noise {b.level_excited_db - b.noise_even_db:.1f} dB below"
        )
    best = result.candidates[0] if result.candidates else None
    if best:
        params = ", ".join(f"{k}={v:.4g}" for k, v in best.params.items())
        print(f"diagnosis: {best.effect} ({params}); explained: {result.explained}")
    print(f"report: {page}")
    return {
        "hidden": MULTISINE_HIDDEN,
        "frames": frames,
        "nonlinearity": m.nonlinearity,
        "diagnosis": best.to_json() if best else None,
        "explained": result.explained,
    }


def run_demo(out: Path) -> dict[str, Any]:
    """Run the demo, print its tables and write its files; returns the summary."""
    out.mkdir(parents=True, exist_ok=True)
    print("Camera model S(z) = (1 + z^-1)/2 (eq. 1), derived from the exposure window")
    print("   fs    f_hz   gain_db  phase_deg")
    tables = {}
    for fs in (100.0, 200.0):
        tables[f"{fs:g}"] = _bode_table(fs)
        for row in tables[f"{fs:g}"][::4]:
            print(f"{fs:5.0f} {row['f_hz']:7.1f} {row['gain_db']:9.3f} {row['phase_deg']:10.2f}")
    g20 = tables["100"][19]["gain_db"]
    print(f"20 Hz at 100 frames/s: eq. (1) gives {g20:.2f} dB; the paper says 'at least 25 dB'.")
    _plot_bode(out / "camera_bode.png")

    rows, runs = _loops()
    print(
        "\nDiscrete-time loop simulation: image steps of +20 px and -30 px, plant with the"
        " camera, K = 1"
    )
    print(f"{'case':55s} {'stable':>6s} {'|p|max':>7s}  settling (s)")
    for r in rows:
        settle = ", ".join("-" if s is None else f"{s:.3f}" for s in r["settling_s"])
        print(f"{r['case']:55s} {str(r['stable']):>6s} {r['max_pole_radius']:7.3f}  {settle}")
    _plot_steps(out / "step_responses.png", runs, [bool(r["stable"]) for r in rows])
    print("\nThe visual loop as a ROS 2 node graph (sim, tracker, controller, actuator, recorder):")
    servo = _servo_graph(out)
    lockstep = [row for row in servo if row.get("clock") != "realtime"]
    if any(row["exit"] != 0 or not row.get("frames") for row in lockstep):
        raise RuntimeError("a servo graph run failed: see the logs named above")
    for row in servo:
        if row not in lockstep and row["exit"] != 0:
            print(
                f"\nwarning: the live run '{row['case']}' did not hold (exit {row['exit']}):"
                " this machine could not keep the frame rate (frames dropped, commands late:"
                " see its figures above)"
            )
    print(
        "\nThe model-discrepancy workflow: identification (Fig. 5) on the graph with an effect"
        " hidden in the sim, compared with the paper model, diagnosed, added:"
    )
    discrepancy = _discrepancy(out)
    print(
        "\nA multisine identification (every line at once, 200 frames/s) with a"
        " direction-dependent gain hidden in the sim:"
    )
    multisine = _multisine(out)
    print(
        "\nModel health while servoing (200 frames/s, a 2 px multisine on the reference): the"
        " camera's exposure halves mid-run, the monitor names it, the controller is redesigned:"
    )
    health = run_health(out)
    files = [
        "camera_bode.png",
        "step_responses.png",
        "servo_steps.png",
        "improved.yaml",
        "report/report.html",
        "multisine_report/report.html",
        "model_health.png",
    ]
    summary = {
        "camera_bode": tables,
        "loops": rows,
        "servo_graph": servo,
        "discrepancy": discrepancy,
        "multisine": multisine,
        "model_health": health,
        "files": files,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"\nwrote {', '.join(str(out / f) for f in files)}, {out}/summary.json")
    return summary
