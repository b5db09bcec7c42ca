"""The `vs` command in-process: the design contract and one-line errors with exit status 2."""

import json

import pytest

from vs_bringup.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_design_deadbeat_json_contract(capsys):
    code, out, _ = run(
        capsys,
        "design",
        "deadbeat",
        "--model",
        "paper",
        "--fs",
        "100",
        "--gain",
        "1",
        "--reference",
        "ramp",
        "--json",
        "-",
    )
    assert code == 0
    data = json.loads(out)
    assert data["S"] == pytest.approx([1.0, -0.25, -0.75])
    assert data["R"] == pytest.approx([2.5, -1.5])
    assert "1/4 u[k-1] + 3/4 u[k-2]" in data["difference_equation"]


def test_design_text_output_and_evaluation(capsys):
    code, out, _ = run(
        capsys,
        "design",
        "deadbeat",
        "--model",
        "paper-no-camera",
        "--gain",
        "2",
        "--reference",
        "ramp",
        "--evaluate-on",
        "paper",
    )
    assert code == 0
    assert "u[k] = u[k-1] + (1/K)(2 e[k] - e[k-1])" in out
    assert "stable: False" in out.splitlines()[-1]


def test_design_rst_with_added_effect(capsys, tmp_path):
    dest = tmp_path / "rst.json"
    code, _, _ = run(
        capsys,
        "design",
        "rst",
        "--fs",
        "500",
        "--gain",
        "1",
        "--integrator",
        "--add",
        "delay:seconds=0.0005",
        "--json",
        str(dest),
    )
    data = json.loads(dest.read_text())
    assert code == 0 and data["stable"] and data["integrators"] == 1
    assert data["natural_frequency"] == pytest.approx(50.0)


def test_bode_json(capsys):
    code, out, _ = run(capsys, "bode", "--fs", "100", "--freq", "20", "--json", "-")
    assert code == 0 and json.loads(out)["camera"][0]["gain_db"] == pytest.approx(-1.8408, abs=1e-4)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["design", "deadbeat", "--add", "wobble"], "unknown effect 'wobble'"),
        (["design", "deadbeat", "--add", "delay:seconds=-0.001"], "delay.seconds must be > 0"),
        (["design", "deadbeat", "--add", "exposure:fraction=1.2"], "fraction must be <= 1"),
        (["design", "deadbeat", "--gain", "0"], "must be a positive number"),
        (["design", "rst", "--damping", "-1"], "must be a positive number"),
        (["design", "rst", "--natural-period", "0"], "must be a positive number"),
        (["design", "deadbeat", "--model", "nope.yaml"], "neither a built-in"),
        (["design", "lqr"], "invalid choice"),
        (["launch-rocket"], "invalid choice"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_launch_help_names_and_explains_every_graph(capsys):
    """`vs launch --help` said "servo or sense" while ident and calibrate existed."""
    from vs_bringup.cli import main
    from vs_bringup.launch import GRAPHS

    with pytest.raises(SystemExit):
        main(["launch", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for graph in GRAPHS:
        assert f"{graph}: " in text, graph
    assert "sense: camera and tracker only, no motion" in text
