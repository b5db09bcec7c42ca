"""The visual servo: a lost marker never becomes a command; the reference schedule."""

import math
from dataclasses import replace

import numpy as np
import pytest

from vs_control.servo import ServoSettings, VisualServo, build_controller, reference_schedule


def test_nan_gives_the_safe_output_and_recovery_restarts_from_rest():
    c = build_controller(ServoSettings(kind="deadbeat", frame_rate=100.0, interaction_gain=100.0))
    servo = VisualServo(c)
    servo.set_reference(10.0)
    first = servo.update(0.0)
    assert first.status == "ok" and first.command == np.float64(first.command) != 0.0
    lost = servo.update(math.nan)
    assert (lost.command, lost.status) == (0.0, "lost")
    back = servo.update(0.0)
    assert back.status == "recovered" and back.command == first.command  # law was reset


def test_start_is_bumpless_for_a_two_degree_of_freedom_law():
    c = build_controller(ServoSettings(kind="rst", frame_rate=500.0, integrator=True))
    servo = VisualServo(c)
    servo.set_reference(127.5)
    assert np.allclose([servo.update(127.5).command for _ in range(5)], 0.0, atol=1e-9)


def test_no_reference_yet_is_safe():
    servo = VisualServo(build_controller(ServoSettings()))
    assert servo.update(5.0).status == "lost"


def test_designs_from_settings_match_the_synthesis():
    c = build_controller(ServoSettings(kind="deadbeat", frame_rate=100.0, interaction_gain=100.0))
    assert np.allclose(c.s, [1.0, -0.25, -0.75])  # K = T K_M K_I = 1
    p = build_controller(ServoSettings(kind="p", p_gain=0.5, interaction_gain=100.0))
    assert p.r[0] == 0.5


def test_reference_schedule():
    steps = [0.2, 10.0, 0.7, 0.0]
    assert [reference_schedule(steps, 100.0, t) for t in (0.0, 0.3, 0.8)] == [100.0, 110.0, 100.0]


def test_the_actuation_delay_is_designed_for_as_a_compute_delay():
    """One frame of actuation delay at 100 frames/s: deadbeat settles in one sample more
    (4 samples, 40 ms); the paper's deadbeat (designed for none) is unstable on that plant."""
    from vs_control.design import settling_samples
    from vs_control.servo import design_model

    s = ServoSettings(kind="deadbeat", frame_rate=100.0, actuation_delay=0.01)
    model = design_model(s)
    assert model.effect("compute_delay")["seconds"] == 0.01
    c = build_controller(s)
    assert np.allclose(np.abs(c.poles()), 0.0, atol=1e-6)
    assert settling_samples(c, model) == 4
    paper = build_controller(ServoSettings(kind="deadbeat", frame_rate=100.0))
    assert settling_samples(paper, design_model(ServoSettings())) == 3
    radius = np.max(np.abs(paper.poles(model.plant())))
    assert radius == pytest.approx(1.306, abs=1e-3) and not paper.is_stable(model.plant())


def test_a_compute_delay_of_the_model_file_adds_to_the_actuation_delay(tmp_path):
    from vs_control.servo import design_model

    f = tmp_path / "rig.yaml"
    f.write_text(
        "frame_rate: 500\neffects:\n  - {effect: exposure, fraction: 1.0}\n"
        "  - {effect: compute_delay, seconds: 0.0005}\n"
    )
    m = design_model(ServoSettings(model=str(f), frame_rate=500.0, actuation_delay=0.004))
    assert m.effect("compute_delay")["seconds"] == pytest.approx(0.0045)


def test_auto_chooses_deadbeat_up_to_one_frame_of_delay_and_the_rst_beyond():
    """Fig. 10's deadbeat at 100 frames/s with its one-frame delay; at 500 frames/s the live
    graph's 6 ms (3 frames) gets Fig. 12's RST with an integrator, whose command stays small."""
    from vs_control.servo import resolve_kind

    live100 = resolve_kind(ServoSettings(kind="auto", frame_rate=100.0, actuation_delay=0.01))
    assert live100.kind == "deadbeat"
    lock500 = resolve_kind(ServoSettings(kind="auto", frame_rate=500.0, actuation_delay=0.0))
    assert lock500.kind == "deadbeat"
    live500 = resolve_kind(ServoSettings(kind="auto", frame_rate=500.0, actuation_delay=0.006))
    assert (live500.kind, live500.integrator, live500.natural_period) == ("rst", True, 10.0)
    explicit = ServoSettings(kind="deadbeat", frame_rate=500.0, actuation_delay=0.006)
    assert resolve_kind(explicit) is explicit  # an explicit choice is kept
    # the reason, in numbers: the deadbeat's error gain (per px, over K) at 1 and 3 frames
    one = build_controller(replace(live100, kind="deadbeat"))
    three = build_controller(
        ServoSettings(kind="deadbeat", frame_rate=500.0, actuation_delay=0.006)
    )
    assert "7/2 e[k]" in one.difference_equation()
    assert "55/2 e[k]" in three.difference_equation()


def closed_loop(settings: ServoSettings, missing: set[int], bridge: bool, n: int = 60):  # noqa: ANN201
    """The servo on its own design plant (A y = B u), a 10 px step at sample 10; at the samples
    in `missing` the servo sees no frame and the plant gets the last command again (what the
    actuator holds). Returns centroids and commands."""
    c = build_controller(settings)
    assert c.plant is not None  # a synthesised controller keeps its design plant
    servo = VisualServo(c)
    a, b = np.asarray(c.plant.den), np.asarray(c.plant.num)
    y, u, last = np.zeros(n), np.zeros(n), None
    for k in range(n):
        y[k] = -sum(a[i] * y[k - i] for i in range(1, a.size) if k >= i) + sum(
            b[i] * u[k - i] for i in range(1, b.size) if k >= i
        )
        servo.set_reference(10.0 if k >= 10 else 0.0)
        if k in missing:
            u[k] = u[k - 1]
            continue
        missed = k - last - 1 if last is not None and bridge else 0
        u[k], last = servo.update(float(y[k]), missed).command, k
    return y, u


def test_a_missed_frame_is_bridged_so_the_deadbeat_keeps_its_transient():
    """100 frames/s, one frame of actuation delay: the ramp-target deadbeat's own transient
    peaks at 22.5 px (125 % overshoot, by design) and settles at sample 14. A frame missed at
    sample 12 (mid-transient): the actuator held the 35-unit command one frame more. Bridged
    (the law stepped over the instant with the held command and the plant's prediction), the
    peak stays 22.5 px and it settles 2 samples later; read as consecutive frames (as before),
    the law fights its own held command: 37.5 px over (the 377 % the live demo showed) and
    commands of 117.5."""
    s = ServoSettings(kind="deadbeat", frame_rate=100.0, actuation_delay=0.01)
    y0, _ = closed_loop(s, set(), True)
    y1, u1 = closed_loop(s, {12}, True)
    y2, u2 = closed_loop(s, {12}, False)
    assert y0.max() - 10 == pytest.approx(12.5) and y1.max() - 10 == pytest.approx(12.5)
    assert y2.max() - 10 == pytest.approx(37.5)
    assert np.abs(u1).max() == pytest.approx(35.0) and np.abs(u2).max() == pytest.approx(117.5)

    def settled(y: np.ndarray) -> int:
        return next(k for k in range(10, y.size) if np.all(np.abs(y[k:] - 10.0) < 0.5))

    assert (settled(y0), settled(y1), settled(y2)) == (14, 16, 18)
    assert np.abs(y1[-10:] - 10.0).max() < 1e-9  # deadbeat again: exactly on the reference


def test_a_gap_longer_than_max_missed_restarts_the_law_from_the_measurement():
    """Beyond MAX_MISSED frames nothing is bridged: the law restarts bumplessly (no kick)."""
    from vs_control.servo import MAX_MISSED

    servo = VisualServo(build_controller(ServoSettings(kind="deadbeat", frame_rate=100.0)))
    servo.set_reference(50.0)
    for _ in range(5):
        servo.update(50.0)
    out = servo.update(50.0, missed=MAX_MISSED + 1)
    assert out.command == pytest.approx(0.0, abs=1e-12) and servo.bridged == 0
    servo.update(50.0, missed=2)
    assert servo.bridged == 2


def _servo_loop(servo, plant, frames, reference, switch_at=None, new=None):
    """The servo on its design plant A y = B u (z^-1 polynomials) toward `reference` px from
    0; `new` takes over at frame `switch_at`. Returns the commands and the centroids."""
    a, b = np.asarray(plant.den, float), np.asarray(plant.num, float)
    ys, us = [0.0] * a.size, [0.0] * b.size  # newest first
    commands, centroids = [], []
    for k in range(frames):
        y = (b[1:] @ us[: b.size - 1] - a[1:] @ ys[: a.size - 1]) / a[0]  # b_0 = 0: causal
        ys.insert(0, y)
        if k == switch_at:
            servo.switch(new)
        servo.set_reference(reference)
        us.insert(0, servo.update(float(y)).command)
        commands.append(us[0])
        centroids.append(y)
    return np.array(commands), np.array(centroids)


@pytest.mark.parametrize("kind", ["deadbeat", "rst"])
def test_a_switch_to_the_same_law_changes_no_command(kind):
    """The switch replays the loop's own signals: the law goes on as if never switched."""
    s = ServoSettings(kind=kind, frame_rate=200.0, integrator=kind == "rst", reference="step")
    c = build_controller(s)
    same, y = _servo_loop(VisualServo(c), c.plant, 400, 10.0)
    assert y[-1] == pytest.approx(10.0, abs=1e-3)  # the loop closes and settles
    switched, _ = _servo_loop(VisualServo(c), c.plant, 400, 10.0, 7, build_controller(s))
    np.testing.assert_allclose(switched, same, rtol=0, atol=1e-9)


def test_a_switch_to_a_redesigned_law_at_rest_commands_nothing():
    """Settled (r = y, u = 0): the new law, designed for half the exposure, starts from rest."""
    s = ServoSettings(kind="rst", frame_rate=200.0, integrator=True, interaction_gain=100.0)
    servo = VisualServo(build_controller(s))
    servo.set_reference(127.5)
    for _ in range(20):
        servo.update(127.5)
    servo.switch(build_controller(replace(s, natural_period=4.0)))
    # zero to the rounding of the redesign's coefficients (2e-12 on one CPU, 0 on another)
    assert np.allclose([servo.update(127.5).command for _ in range(10)], 0.0, atol=1e-9)


def test_a_thresholded_law_switches_without_a_kick():
    s = ServoSettings(kind="rst", frame_rate=500.0, integrator=True, threshold=0.5)
    c = build_controller(s)
    servo = VisualServo(c, threshold=0.5)
    servo.set_reference(3.0)
    for _ in range(30):
        servo.update(3.0)
    servo.switch(c)
    assert servo.update(3.0).command == pytest.approx(0.0, abs=1e-12)
