"""The launcher's verdict: the loop that did not run, said apart from the recorder that lost."""

import pytest

from vs_bringup.verdict import Recording, verdict


def test_the_issue_run_is_the_recorders_loss_not_the_loops():
    """Constructed like issue 24's run, 6 s at 1000 frames/s: the sim published 5998 frames,
    the bag holds 4966 (a recorder that fell behind): the loop ran, the recorder lost 1032 of
    them (17.21 %), exit 1 (the launcher said "the loop did not run")."""
    code, lines = verdict(Recording(expected=6000, in_bag=4966, commands=4966, published=5998))
    assert code == 1
    assert lines == [
        "the recorder lost 1032 of 5998 frames (17.21 %): the loop ran, the bag misses them"
        " (more than 0.1 %)"
    ]


def test_without_the_sims_count_the_recorders_own_count_of_losses_is_used():
    r = Recording(
        expected=6000,
        in_bag=5975,
        commands=5962,
        lost={"/actuator/encoder": 14, "/control/command": 11, "/diagnostics": 0},
    )
    assert r.made() == 5989
    code, lines = verdict(r)
    assert code == 1  # 14 of 5989 is 0.23 %
    assert lines == [
        "the recorder lost 14 of 5989 frames (0.23 %) and 11 on /control/command: the loop"
        " ran, the bag misses them (more than 0.1 %)"
    ]


def test_a_loss_within_the_tolerance_is_said_and_passes():
    code, lines = verdict(Recording(expected=6000, in_bag=5993, commands=5990, published=5996))
    assert code == 0
    assert lines == [
        "the recorder lost 3 of 5996 frames (0.05 %): the loop ran, the bag misses them"
    ]


def test_a_complete_recording_says_nothing():
    r = Recording(expected=6000, in_bag=5996, commands=5989, published=5996, lost={"/x": 0})
    assert verdict(r) == (0, [])


@pytest.mark.parametrize(
    ("recording", "says"),
    [
        (
            Recording(expected=6000, in_bag=5000, commands=4990, published=5000),
            "the loop did not run: 5000 of 6000 frames made and 4990 commands sent (5000"
            " frames and 4990 commands recorded)",
        ),
        (
            Recording(expected=6000, in_bag=5996, commands=0, published=5996),
            "the loop did not run: 5996 of 6000 frames made and 0 commands sent (5996 frames"
            " and 0 commands recorded)",
        ),
    ],
    ids=["too-few-frames", "no-command"],
)
def test_a_loop_that_did_not_run_is_the_loops(recording, says):
    assert verdict(recording) == (1, [says])


def test_commands_the_recorder_lost_were_still_sent():
    r = Recording(
        expected=100, in_bag=100, commands=0, published=100, lost={"/control/command": 100}
    )
    code, lines = verdict(r)
    assert code == 1 and lines[0].startswith("the recorder lost 0 of 100 frames (0.00 %) and 100")


def test_a_run_without_duration_judges_only_the_recording():
    assert verdict(Recording(expected=0, in_bag=10, commands=10, published=10)) == (0, [])


def test_the_sims_count_comes_from_its_closing_line(tmp_path):
    from vs_bringup.launch import frames_published
    from vs_sim.run import SimRun

    run = SimRun(1e-3, 6.0, lockstep=False)
    run.frames = 5996
    (tmp_path / "tracker.log").write_text("[INFO] [1.0] [tracker]: 5990 images\n")
    (tmp_path / "sim.log").write_text(f"[INFO] [1797600148.59] [sim]: {run.end_line(6006)}\n")
    assert frames_published(tmp_path) == 5996
    (tmp_path / "sim.log").write_text("[INFO] [1.0] [sim]: waiting for the graph\n")
    assert frames_published(tmp_path) is None
