"""`make demo`'s figures, drawn from made-up runs (no graph): step_responses.png has a legend
in every panel and says where a panel clips a diverging loop; servo_steps.png's titles name
each step ('step 1: 127.5 -> 137.5 px, settles in 30 ms; step 2: ...')."""

from __future__ import annotations

import numpy as np
import pytest

from vs_bags.reader import Series
from vs_bringup import demo
from vs_control.loop_simulation import LoopRun
from vs_experiments.servo_report import ServoReport, StepResult

LABELS = ["reference", "centroid (camera)", "arm position x K_I (encoder)"]


@pytest.fixture
def saved(monkeypatch) -> list:
    """Each figure saved and its renderer, drawn as savefig is called (the demo closes it)."""
    from matplotlib.figure import Figure

    out = []
    original = Figure.savefig

    def savefig(fig, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003
        fig.canvas.draw()
        out.append((fig, fig.canvas.get_renderer()))
        return original(fig, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return out


def run(output: np.ndarray, encoder: np.ndarray | None = None) -> LoopRun:
    ref = np.where(np.arange(output.size) >= 10, 20.0, 0.0)
    enc = output if encoder is None else encoder
    return LoopRun(0.01, ref, output, np.zeros(output.size), {"encoder": enc})


def runs() -> list:
    k = np.arange(100)
    settled = np.where(k >= 12, 20.0, 0.0)
    diverging = np.where(k >= 12, 20.0 * 1.3 ** (k - 12) * (-1.0) ** k, 0.0)
    arm_over = settled.copy()
    arm_over[12] = 75.0  # the arm alone overshoots the range
    return [
        ("settles", run(settled)),
        ("diverges", run(diverging)),
        ("the arm overshoots", run(settled, arm_over)),
    ]


def inside(fig, box) -> bool:  # noqa: ANN001
    b = fig.bbox
    return (
        box.x0 >= b.x0 - 0.5
        and box.x1 <= b.x1 + 0.5
        and box.y0 >= b.y0 - 0.5
        and box.y1 <= b.y1 + 0.5
    )


def test_every_step_response_panel_has_its_own_legend(tmp_path, saved):
    demo._plot_steps(tmp_path / "step_responses.png", runs())
    ((fig, renderer),) = saved
    assert (tmp_path / "step_responses.png").stat().st_size > 10_000
    assert len(fig.axes) == 3
    for ax in fig.axes:
        legend = ax.get_legend()
        assert legend is not None, ax.get_title()
        assert [t.get_text() for t in legend.get_texts()] == LABELS
        assert inside(fig, legend.get_window_extent(renderer))


def test_a_clipped_step_response_panel_says_so(tmp_path, saved):
    """+-60 px: the diverging loop's panel says it clips it (and, told the loop is unstable,
    that it diverges); a panel whose arm alone leaves the range says that; one within it
    says nothing."""
    demo._plot_steps(tmp_path / "steps.png", runs(), [True, False, True])
    ((fig, _),) = saved
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0] == "settles"
    assert titles[1].startswith("diverges\nclipped at \u00b160 px: diverges, centroid up to ")
    assert "arm up to" in titles[1]
    assert titles[2] == "the arm overshoots\nclipped at \u00b160 px: arm up to 75 px"
    assert all(ax.get_ylim() == (-60.0, 60.0) for ax in fig.axes)


def test_the_clip_note():
    assert demo._clip_note(-60, 60, {"centroid": np.array([0.0, 59.0, np.nan])}) == ""
    assert (
        demo._clip_note(100.0, 160.0, {"centroid": np.array([90.0, 120.0, 170.0])})
        == "clipped at 100 to 160 px: centroid 90 to 170 px"
    )


def steps() -> list[StepResult]:
    return [
        StepResult(0.2, 10.0, 0.03, 73.0, 137.5),
        StepResult(0.7, -10.0, 0.03, 74.0, 127.5),
    ]


def test_the_servo_titles_name_each_step():
    """Not 'settles in 30 ms, settles in 30 ms': which step, from where to where."""
    title = demo._servo_title("deadbeat (Fig. 10)", ServoReport(steps(), 1.0, None, 120))
    assert title == (
        "deadbeat (Fig. 10)\nstep 1: 127.5 -> 137.5 px, settles in 30 ms;"
        " step 2: 137.5 -> 127.5 px, settles in 30 ms"
    )
    unstable = [StepResult(0.2, 10.0, None, 400.0, 137.5)]
    text = demo._servo_title("Fig. 11", ServoReport(unstable, 1.0, None, 120))
    assert text == "Fig. 11\nstep 1: 127.5 -> 137.5 px, does not settle"
    assert demo._servo_title("idle", ServoReport([], 0.0, None, 10)) == "idle\nno step"


def test_a_live_servo_title_adds_the_hop_at_the_actuator():
    status = {
        "/actuator": {
            "latency_run_p50_ms": "1.6",
            "latency_run_p99_ms": "2.4",
            "latency_max_ever_ms": "7.5",
        }
    }
    rep = ServoReport(steps(), 1.0, (1.0, 2.0), 120, status=status)
    lines = demo._servo_title("live", rep).split("\n")
    assert lines[1].startswith("step 1: 127.5 -> 137.5 px")
    assert lines[2] == "image to command at the actuator p50 1.6 ms, p99 2.4 ms"


def test_a_servo_panel_names_its_steps_has_a_legend_and_says_what_it_clips():
    from vs_analysis.report import pyplot

    plt = pyplot()
    t = np.arange(120) * 0.01
    ref = Series(
        np.array([0.0, 0.2, 0.7]), np.array([0.0, 0.2, 0.7]), np.array([127.5, 137.5, 127.5])
    )
    c = 127.5 + np.where((t >= 0.2) & (t < 0.7), 10.0, 0.0)
    c[40] = 200.0  # beyond reference + 25 px
    fig, ax = plt.subplots(layout="constrained")
    try:
        demo._servo_panel(ax, "Fig. 11", ServoReport(steps(), 1.0, None, 120), Series(t, t, c), ref)
        fig.canvas.draw()
        title = ax.get_title()
        assert "step 1: 127.5 -> 137.5 px, settles in 30 ms; step 2: 137.5 -> 127.5 px" in title
        assert title.endswith("clipped at 102.5 to 162.5 px: centroid 127.5 to 200 px")
        legend = ax.get_legend()
        assert [x.get_text() for x in legend.get_texts()] == ["reference", "centroid (tracked)"]
        assert inside(fig, legend.get_window_extent(fig.canvas.get_renderer()))
    finally:
        plt.close(fig)
