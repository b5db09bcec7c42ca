"""vs_analysis.report's overlay figure: every legend lies inside the saved image, however long
the models' names (the integrator's overlay.png cut the legend off at the right edge)."""

from __future__ import annotations

import numpy as np
import pytest

from vs_analysis import report
from vs_analysis.compare import Measurement
from vs_analysis.frequency import segments
from vs_model.effects import TransportDelay
from vs_model.modelfile import builtin

LONG = "after: paper+delay+encoder_quantization+exposure (a long model name)"


def measurement(fs: float = 100.0, f: float = 5.0) -> Measurement:
    k = np.arange(int(12 * fs / f))
    u = 0.5 * np.sin(2 * np.pi * f * k / fs)
    enc = np.cumsum(u) / fs
    return Measurement(fs, 0, [], [], "test", enc, 100.0 * enc, u, segments(u, fs))


def models() -> list:
    paper = builtin("paper", 100.0)
    data = {"camera": {"interaction_gain": 100.0}}
    return [
        ("before: paper", paper, data),
        (LONG, paper.with_effect(TransportDelay(seconds=1e-3)), data),
    ]


def inches(fig, bbox):  # noqa: ANN001
    return bbox.transformed(fig.dpi_scale_trans.inverted())


def inside(inner, outer, tol: float = 1e-3) -> bool:  # noqa: ANN001
    return (
        inner.x0 >= outer.x0 - tol
        and inner.y0 >= outer.y0 - tol
        and inner.x1 <= outer.x1 + tol
        and inner.y1 <= outer.y1 + tol
    )


@pytest.fixture
def saved(monkeypatch) -> list:
    """Each figure saved, with the region of it the image holds (inches) and its legends'
    extents (inches), taken as savefig is called."""
    from matplotlib.figure import Figure

    out = []
    original = Figure.savefig

    def savefig(fig, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003
        # drawn at the image's dpi, as savefig draws it: text does not scale exactly with the
        # dpi, so a layout fixed at the figure's own dpi can overflow at another
        dpi = fig.dpi
        fig.set_dpi(kwargs.get("dpi", dpi))
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        if kwargs.get("bbox_inches") == "tight":
            region = fig.get_tightbbox(renderer).padded(kwargs.get("pad_inches", 0.1))
        else:
            region = fig.bbox_inches
        legends = [inches(fig, a.get_legend().get_window_extent(renderer)) for a in fig.axes]
        out.append((region, legends, [a.get_legend() for a in fig.axes]))
        fig.set_dpi(dpi)
        return original(fig, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return out


def test_the_overlay_legends_lie_inside_the_saved_image(tmp_path, saved):
    path = report.plot_overlay(measurement(), models(), tmp_path)
    assert path == tmp_path / "overlay.png" and path.stat().st_size > 10_000
    ((region, legends, handles),) = saved
    assert len(legends) == 3
    for box in legends:
        assert inside(box, region), (box, region)
    texts = [t.get_text().replace("\n", " ") for t in handles[0].get_texts()]
    assert f"{LONG}: from the measured command" in texts  # wrapped, not shortened


def test_the_overlay_figure_itself_holds_its_legends():
    """Without bbox_inches='tight' too: the layout makes room for the legends, at the dpi
    the report saves it at."""
    plt = report.pyplot()
    fig = report.overlay_figure(measurement(), models())
    try:
        fig.set_dpi(90)
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        for ax in fig.axes:
            box = ax.get_legend().get_window_extent(renderer)
            assert inside(box, fig.bbox, tol=0.5), (box, fig.bbox)
            assert box.x0 >= ax.get_window_extent(renderer).x1  # beside the data, not on it
    finally:
        plt.close(fig)


def test_a_multisine_report_draws_the_distortion_levels(tmp_path):
    """The report of a multisine recording adds distortion.png: per path the output's power
    at the excited, odd detection and even lines against the noise (as FdiTools draws it)."""
    import numpy as np
    from scipy import signal

    from vs_analysis.compare import Measurement
    from vs_analysis.multisine import Layout, bla, points
    from vs_analysis.report import distortion_figure

    n, lines = 100, (1, 3, 7, 9)
    layout = Layout(n, lines, (5,), 2, (20, 240))
    rng = np.random.default_rng(0)
    spectrum = np.zeros(n // 2 + 1, complex)
    spectrum[list(lines)] = np.exp(2j * np.pi * rng.uniform(size=len(lines)))
    x = np.fft.irfft(spectrum, n)
    u = np.concatenate([x[80:], x, x, x[80:], x, x])
    y = signal.lfilter([0.0, 0.5], [1.0, -0.5], u)
    y = y + 20.0 * y**2 + 1e-4 * rng.standard_normal(y.size)
    path = bla(u, y, layout, 100.0)
    m = Measurement(
        100.0,
        0,
        points(path, layout),
        points(path, layout),
        "multisine",
        u,
        y,
        u,
        [],
        [],
        {},
        layout,
        {"camera": path, "motor": path},
    )
    fig = distortion_figure(m)
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == ["camera: output spectrum, even", "motor: output spectrum, even"]
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels[:2] == ["noise", "excited lines"] and "40 dB below" in labels[-1]
