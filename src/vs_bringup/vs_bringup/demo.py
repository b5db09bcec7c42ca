"""`make demo` (foundation stage): the camera model, the paper's controllers, their loops.

Writes DIR/camera_bode.png, DIR/step_responses.png and DIR/summary.json, and prints tables.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from vs_control.design import DesignRequest, design, poles_json
from vs_control.loop_simulation import ControlLaw, simulate, step_metrics, steps
from vs_control.paper import printed_eq3
from vs_model.effects import ExposureAveraging, TransportDelay
from vs_model.modelfile import builtin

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


def _loops() -> tuple[list[dict[str, object]], list[tuple[str, object]]]:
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


def _plot_steps(path: Path, runs: list[tuple[str, object]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(runs), 1, figsize=(8, 2.1 * len(runs)))
    for ax, (label, run) in zip(axes, runs):
        ax.plot(run.time, run.reference, "k--", lw=1, label="reference")
        y = np.clip(run.output, -60, 60)
        ax.plot(run.time, y, "C0", drawstyle="steps-post", label="centroid (camera)")
        enc = np.clip(run.extra["encoder"], -60, 60)
        ax.plot(
            run.time,
            enc,
            "C3",
            lw=0.8,
            alpha=0.7,
            drawstyle="steps-post",
            label="arm position x K_I (encoder)",
        )
        ax.set_ylim(-60, 60)
        ax.set_title(label, fontsize=9)
        ax.set_ylabel("pixels")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("time, s")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def run_demo(out: Path) -> dict[str, object]:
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
    print("\nImage-space steps of +20 px and -10 px on the plant with the camera (K = 1)")
    print(f"{'case':55s} {'stable':>6s} {'|p|max':>7s}  settling (s)")
    for r in rows:
        settle = ", ".join("-" if s is None else f"{s:.3f}" for s in r["settling_s"])  # type: ignore[union-attr]
        print(f"{r['case']:55s} {str(r['stable']):>6s} {r['max_pole_radius']:7.3f}  {settle}")
    _plot_steps(out / "step_responses.png", runs)
    summary = {
        "camera_bode": tables,
        "loops": rows,
        "files": ["camera_bode.png", "step_responses.png"],
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"\nwrote {out}/camera_bode.png, {out}/step_responses.png, {out}/summary.json")
    return summary
