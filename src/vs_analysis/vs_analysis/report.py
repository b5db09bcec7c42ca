"""Reports: PNG figures and one self-contained HTML page (figures embedded) per analysis.

Figures: Bode of each path with the measured points (error bars: 2 sd), the model before and
after; the error Bode (measured / model) before and after; a time-domain overlay of the measured
signals and what each model predicts from the measured input, on one segment.
"""

from __future__ import annotations

import base64
import html
import json
import textwrap
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from vs_model.loop import LoopModel

from .compare import Comparison, Measurement, compare
from .predict import predicted_centroid, predicted_motion

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .diagnose import DiagnosisResult


def pyplot() -> ModuleType:
    """matplotlib.pyplot on the file-only Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _points(data: Comparison, path: str) -> tuple[np.ndarray, ...]:
    pts = data[path]["points"]
    f = np.array([p["f_hz"] for p in pts])
    mg = np.array([p["measured"]["gain_db"] for p in pts])
    mp = np.array([p["measured"]["phase_deg"] for p in pts])
    sg = np.array([p["measured"]["gain_sd_db"] for p in pts])
    sp = np.array([p["measured"]["phase_sd_deg"] for p in pts])
    og = np.array([p["model"]["gain_db"] for p in pts])
    op = np.array([p["model"]["phase_deg"] for p in pts])
    return f, mg, mp, np.nan_to_num(sg), np.nan_to_num(sp), og, op


def finish_bode(fig: Figure, ag: Axes, ap: Axes, title: str, path: Path) -> None:
    """Label a gain/phase pair of axes, save the figure to `path` and close it."""
    ag.set_title(title)
    ag.set_ylabel("gain, dB")
    ap.set_ylabel("phase, deg")
    ap.set_xlabel("frequency, Hz")
    ag.legend(fontsize=8)
    for a in (ag, ap):
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    pyplot().close(fig)


def plot_bode(runs: list[tuple[str, Comparison]], out: Path) -> list[Path]:
    """Per path: measured points with 2-sd bars and each model's response; then the error Bode."""
    plt = pyplot()
    files = []
    for path in ("camera", "motor"):
        fig, (ag, ap) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        f, mg, mp, sg, sp, _, _ = _points(runs[0][1], path)
        ag.errorbar(f, mg, yerr=2 * sg, fmt="o", color="k", ms=4, label="measured", zorder=3)
        ap.errorbar(f, mp, yerr=2 * sp, fmt="o", color="k", ms=4, zorder=3)
        for (label, data), color in zip(runs, ("C3", "C0", "C2")):
            f, _, _, _, _, og, op = _points(data, path)
            order = np.argsort(f, kind="stable")
            ag.plot(f[order], og[order], "-", color=color, label=f"model: {label}")
            ap.plot(f[order], op[order], "-", color=color)
        title = (
            "camera: encoder -> centroid / K_I" if path == "camera" else "motor: command -> encoder"
        )
        files.append(out / f"bode_{path}.png")
        finish_bode(fig, ag, ap, title, files[-1])
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex="col")
    for col, path in enumerate(("camera", "motor")):
        for (label, data), color in zip(runs, ("C3", "C0", "C2")):
            pts = data[path]["points"]
            f = np.array([p["f_hz"] for p in pts])
            eg = np.array([p["error_gain_db"] for p in pts])
            ep = np.array([p["error_phase_deg"] for p in pts])
            sg = np.nan_to_num([p["measured"]["gain_sd_db"] for p in pts])
            sp = np.nan_to_num([p["measured"]["phase_sd_deg"] for p in pts])
            lab = f"{label} (error {data[path]['error']:.3g})"
            axes[0, col].errorbar(f, eg, yerr=2 * sg, fmt="o-", color=color, ms=3, label=lab)
            axes[1, col].errorbar(f, ep, yerr=2 * sp, fmt="o-", color=color, ms=3)
        axes[0, col].set_title(f"{path}: measured / model")
        axes[0, col].legend(fontsize=8)
        axes[1, col].set_xlabel("frequency, Hz")
        for a in axes[:, col]:
            a.axhline(0, color="k", lw=0.8)
            a.grid(alpha=0.3)
    axes[0, 0].set_ylabel("gain error, dB")
    axes[1, 0].set_ylabel("phase error, deg")
    fig.tight_layout()
    files.append(out / "error_bode.png")
    fig.savefig(files[-1], dpi=90)
    plt.close(fig)
    return files


def overlay_figure(m: Measurement, models: list[tuple[str, LoopModel, Comparison]]) -> Figure:
    """The overlay's figure: measured encoder and centroid on the middle segment, and each
    model's prediction, each panel's legend to the right of it. The constrained layout makes
    room for the legends, so they lie inside the figure however long the models' names (long
    labels wrap, so the axes keep most of the width)."""
    plt = pyplot()

    def wrap(text: str) -> str:
        return textwrap.fill(text, 48, break_on_hyphens=False)

    seg = m.segments[len(m.segments) // 2]
    a, b = seg.crossings[0], seg.crossings[-1]
    b = min(b, a + int(round(4 * m.fs / seg.f_hz)) + 1)  # four periods
    t = np.arange(a, b) / m.fs
    fig: Figure
    fig, (ae, ac, ar) = plt.subplots(
        3,
        1,
        figsize=(11, 8),
        sharex=True,
        gridspec_kw={"height_ratios": [2, 2, 1.3]},
        layout="constrained",
    )
    ae.plot(t, m.encoder[a:b], "k.", ms=5, label="measured encoder")
    cen = m.centroid[a:b] - np.nanmean(m.centroid[a:b])
    ac.plot(t, cen, "k.", ms=5, label="measured centroid")
    for (label, model, data), color in zip(models, ("C3", "C0", "C2")):
        model = model.with_frame_rate(m.fs)
        enc, _ = predicted_motion(model, m.command, m.encoder, [seg])
        ae.plot(t, enc[a:b], "-", color=color, label=wrap(f"{label}: from the measured command"))
        scale = data["camera"]["interaction_gain"]
        c = predicted_centroid(model, m.encoder)[a:b] * scale / model.small_signal_interaction()
        c = c - np.mean(c)
        ac.plot(t, c, "-", color=color, label=wrap(f"{label}: from the measured encoder"))
        ar.plot(t, cen - c, ".-", color=color, label=wrap(label))
    ae.set_title(
        "time domain: a multisine realisation"
        if m.layout is not None
        else f"time domain at {seg.f_hz:.3g} Hz"
    )
    ae.set_ylabel("encoder, rad")
    ac.set_ylabel("centroid - mean, px")
    ar.set_ylabel("measured - model, px")
    ar.set_xlabel("time, s")
    for ax in (ae, ac, ar):
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
        ax.grid(alpha=0.3)
    return fig


def plot_overlay(
    m: Measurement, models: list[tuple[str, LoopModel, Comparison]], out: Path
) -> Path:
    """DIR/overlay.png: `overlay_figure` saved (bbox_inches='tight' trims, never cuts)."""
    fig = overlay_figure(m, models)
    path = out / "overlay.png"
    fig.savefig(path, dpi=90, bbox_inches="tight", pad_inches=0.1)
    pyplot().close(fig)
    return path


# Marks the page with how many figures the browser decoded (the rendering test reads it).
_CHECK = (
    "<script>window.addEventListener('load',()=>{document.body.setAttribute('data-images-ok',"
    "[...document.images].filter(i=>i.complete&&i.naturalWidth>0).length)})</script>"
)


def distortion_figure(m: Measurement) -> Figure:
    """A multisine's output spectrum on each path, as FdiTools plots it: the excited lines,
    the odd detection lines and the even lines, the noise level at every line, and the level
    below which distortion is not reported (vs_model.bla.NEGLIGIBLE_DB)."""
    from vs_model.bla import NEGLIGIBLE_DB

    assert m.layout is not None
    plt = pyplot()
    fig: Figure
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    f0 = m.fs / m.layout.period
    top = max(m.layout.lines) + 2
    for ax, (path, b) in zip(axes, m.bla.items()):
        db = 10 * np.log10(np.maximum(b.power, 1e-30))
        noise = 10 * np.log10(np.maximum(b.noise_power, 1e-30))
        k = np.arange(1, top)
        ax.plot(k * f0, noise[k], color="0.6", label="noise")
        for which, style, label in (
            (m.layout.lines, "ko", "excited lines"),
            (m.layout.detection, "rx", "odd lines left out (odd distortion)"),
            (m.layout.even, "b+", "even lines (even distortion)"),
        ):
            bins = np.asarray(which, int)
            ax.plot(bins * f0, db[bins], style, ms=6, label=label)
        ax.axhline(
            b.level_excited_db + NEGLIGIBLE_DB,
            color="0.3",
            ls="--",
            lw=0.8,
            label=f"{-NEGLIGIBLE_DB:g} dB below the excited lines",
        )
        ax.set_title(f"{path}: output spectrum, {b.verdict}")
        ax.set_xlabel("frequency, Hz")
        ax.set_ylabel("power a line, dB")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower left")
    return fig


def plot_distortion(m: Measurement, out: Path) -> Path:
    """DIR/distortion.png: `distortion_figure` saved."""
    path = out / "distortion.png"
    fig = distortion_figure(m)
    fig.savefig(path, dpi=90, bbox_inches="tight", pad_inches=0.1)
    pyplot().close(fig)
    return path


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<figure><img alt="{path.stem}" src="data:image/png;base64,{data}"></figure>'


def _table(headers: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in headers)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _fmt_params(params: dict[str, float]) -> str:
    return ", ".join(f"{k}={v:.4g}" for k, v in params.items())


def _verdict(d: DiagnosisResult) -> str:
    final = d.final
    verdict = (
        "explained"
        if d.explained
        else f"explained by a combination of {len(final.effects)} effects"
        if final.explained and final.effects
        else "not explained"
    )
    if final.stand_ins and verdict != "not explained":
        verdict += f", with a stand-in ({', '.join(final.stand_ins)}) where no named effect fits"
    return verdict


def _diagnosis_html(d: DiagnosisResult, multisine: bool) -> list[str]:
    """The verdict, the explanation, the accepted effects and the ranking table."""
    final = d.final
    parts = [
        f"<h2>Diagnosis: <span id='verdict'>{_verdict(d)}</span></h2>",
        f"<p id='explanation'>{html.escape(d.explanation)}</p>",
    ]
    if d.residual:
        parts.append(f"<p><b>What remains:</b> {html.escape(d.residual)}</p>")
    if final.effects:
        ratio = final.noise_ratio
        parts.append(
            f"<p><b>Accepted effects:</b> {html.escape(', '.join(final.effects))} "
            f"(explained: {'yes' if final.explained else 'no'}"
            + (f"; {ratio:.3g} times what this recording's noise gives" if ratio else "")
            + ")</p>"
        )
    how = (
        "the multisine's period-to-period scatter"
        if multisine
        else "a bootstrap of the recording, measured with the same estimator"
    )
    parts.append(
        f"<p>x noise: a model's chi2 over what this recording's own noise gives ({how}):"
        " 1 is noise.</p>"
    )
    ranking = [
        [
            str(i + 1),
            c.effect + (" (stand-in: no named effect)" if c.stand_in else ""),
            c.path,
            _fmt_params(c.params),
            ", ".join(
                f"{k} +/- {v:.2g}" if v is not None else f"{k}: not identifiable"
                for k, v in c.uncertainty.items()
            )
            + (" (at its bound)" if c.at_bound else ""),
            f"{c.error_after_both['camera']:.4g}",
            f"{c.error_after_both['motor']:.4g}",
            f"{c.chi2_per_dof:.3g}",
            f"{c.noise_ratio:.3g}",
            f"{max(c.delta_bic, 0.0):.1f}",  # ties can round below 0
            "yes" if c.indistinguishable else "",
        ]
        for i, c in enumerate(d.candidates)
    ]
    headers = [
        "#",
        "effect",
        "path",
        "fitted",
        "1 sd",
        "camera error after",
        "motor error after",
        "chi2/dof",
        "x noise",
        "delta BIC",
        "indistinguishable",
    ]
    return [*parts, "<h2>Ranking</h2>", _table(headers, ranking)]


def write_report(
    out: Path,
    bag: str,
    m: Measurement,
    before: LoopModel,
    after: LoopModel | None = None,
    diagnosis: DiagnosisResult | None = None,
) -> Path:
    """Figures and DIR/report.html for a comparison (and a diagnosis, if given)."""
    out.mkdir(parents=True, exist_ok=True)
    models = [("before: " + before.name, before, compare(m, before))]
    if after is not None:
        models.append(("after: " + after.name, after, compare(m, after)))
    figs = plot_bode([(lab, data) for lab, _, data in models], out)
    figs.append(plot_overlay(m, models, out))
    if m.bla:
        figs.append(plot_distortion(m, out))
    rows = [
        [
            lab,
            mod.with_frame_rate(m.fs).describe(),  # as compared: at the bag's frame rate
            f"{data['camera']['error']:.4g}",
            f"{data['motor']['error']:.4g}",
        ]
        for lab, mod, data in models
    ]
    parts = [
        f"<h1>Model discrepancy report</h1><p>Bag <code>{html.escape(bag)}</code>: "
        f"{len(m.camera)} frequencies at {m.fs:g} frames/s, excitation from "
        f"{html.escape(m.excitation)}, {m.drops} frames missing.</p>",
        "<h2>Error before and after</h2>",
        _table(["", "model", "camera error", "motor error"], rows),
        "<p>error: rms over a path's points of |H_measured / H_model - 1| (0.1 is about 10 % "
        "in gain or 6 deg in phase), the gains calibrated at the lowest frequency. Error bars in "
        "the figures: 2 standard deviations of the mean from the period-to-period scatter.</p>",
    ]
    if diagnosis is not None:
        parts += _diagnosis_html(diagnosis, m.layout is not None)
    parts += ["<h2>Figures</h2>", *(_img(f) for f in figs)]
    if diagnosis is not None:
        parts.append(
            "<h2>Diagnosis JSON</h2><pre>"
            + html.escape(json.dumps(diagnosis.to_json(), indent=1, default=float))
            + "</pre>"
        )
    page = (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        "<title>vs analyze report</title><style>"
        "body{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em}"
        "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:.2em .5em}"
        "img{max-width:100%}pre{background:#f4f4f4;padding:1em;overflow:auto;max-height:30em}"
        "</style></head><body>" + "\n".join(parts) + _CHECK + "</body></html>"
    )
    report = out / "report.html"
    report.write_text(page)
    return report
