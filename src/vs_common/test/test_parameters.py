"""A node's parameter table: declared with descriptors and ranges, defaults computed from
earlier values, bad values one line, the docs and --help written from it."""

from __future__ import annotations

import math

import pytest
import rclpy
from rclpy.parameter import Parameter as RosParameter

from vs_common.loop_timing import default_actuation_delay
from vs_common.parameters import Parameter, ParameterSchema, StartupError, qos_parameter

SCHEMA = ParameterSchema(
    Parameter("frame_rate", 100.0, "loop rate, Hz", 1.0, 5000.0),
    Parameter(
        "delay",
        lambda v: default_actuation_delay(v.number("frame_rate")),
        "s",
        0.0,
        1.0,
        shown="max(1/frame_rate, 6 ms)",
    ),
    Parameter("count", 3, "how many", 1, 10, runtime=True),
    Parameter("kind", "a", "which", choices=("a", "b")),
    Parameter("limit", math.inf, "|u| max"),
    qos_parameter("command", "best_effort"),
)


@pytest.fixture
def node_with(ros_domain):
    made = []

    def make(**overrides):
        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        over = [RosParameter(k, value=v) for k, v in overrides.items()]
        node = rclpy.create_node("n", context=ctx, parameter_overrides=over)
        made.append((node, ctx))
        return node

    yield make
    for node, ctx in made:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


@pytest.fixture
def ros_domain(monkeypatch):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")


def test_declared_with_defaults_computed_from_earlier_values(node_with):
    v = SCHEMA.declare(node_with(frame_rate=500.0))
    assert v.number("frame_rate") == 500.0 and v.number("delay") == pytest.approx(0.006)
    v = SCHEMA.declare(node_with(frame_rate=50.0))
    assert v.number("delay") == pytest.approx(0.02)  # one frame period at 50 frames/s
    assert v.integer("count") == 3 and v.text("kind") == "a" and math.isinf(v.number("limit"))


def test_descriptors_carry_the_range_and_read_only_unless_runtime(node_with):
    node = node_with()
    SCHEMA.declare(node)
    fs, count, kind = node.describe_parameters(["frame_rate", "count", "kind"])
    assert fs.read_only and not count.read_only
    assert (fs.floating_point_range[0].from_value, fs.floating_point_range[0].to_value) == (
        1.0,
        5000.0,
    )
    assert count.integer_range[0].to_value == 10
    assert kind.additional_constraints == "one of: a, b"
    assert SCHEMA.runtime == ("count",)


@pytest.mark.parametrize(
    ("override", "says"),
    [
        ({"frame_rate": 0.5}, "parameter 'frame_rate': "),
        ({"count": 11}, "parameter 'count': "),
        ({"kind": "c"}, "parameter 'kind' must be one of a, b, got 'c'"),
    ],
)
def test_a_bad_value_at_start_is_one_line(node_with, override, says):
    with pytest.raises(StartupError) as err:
        SCHEMA.declare(node_with(**override))
    assert str(err.value).startswith(says) and "\n" not in str(err.value)


def test_the_table_and_the_help_say_each_parameter_once():
    rows = SCHEMA.table()
    assert rows[2] == "| `frame_rate` | `100.0` | 1 to 5000 | no | loop rate, Hz |"
    assert rows[3] == "| `delay` | `max(1/frame_rate, 6 ms)` | 0 to 1 | no | s |"
    assert rows[4] == "| `count` | `3` | 1 to 10 | yes | how many |"
    assert rows[6] == "| `limit` | `.inf` |  | no | \\|u\\| max |"  # a | escaped for markdown
    text = SCHEMA.help_text("x_node", "What it does.")
    assert text.splitlines()[2] == "What it does."
    line = next(ln for ln in text.splitlines() if ln.split()[:1] == ["count"])
    assert line.split(None, 2)[1:] == ["*", "how many (3; 1 to 10)"]
