"""The live bench's judgement of a run and its CPU figures (bench.bench, bench.cpu)."""

import pytest

from bench.bench import DOMAINS, LIVE_DOMAIN, misses
from bench.cpu import CpuSampler, process_name


def test_a_run_on_target_misses_nothing_and_each_target_is_named():
    good = {"command_p99_ms": 1.5, "without_command_percent": 0.1, "recorded_percent": 99.9}
    assert misses(good, 1.0) == []
    bad = {"command_p99_ms": 1.6, "without_command_percent": 0.5, "recorded_percent": 99.0}
    assert misses(bad, 1.0) == ["p99 x1.60", "0.50 % without a drive", "bag 99.00 %"]
    assert misses({}, 1.0) == ["p99 xnan", "nan % without a drive", "bag nan %"]  # no figures


def test_the_live_runs_stay_on_domains_fast_dds_has_ports_for():
    assert LIVE_DOMAIN + DOMAINS - 1 <= 232


@pytest.mark.parametrize(
    ("cmd", "name"),
    [
        (["/venv/bin/python3", "/venv/bin/sim_node", "--ros-args"], "sim"),
        (["/venv/bin/python3", "-m", "bench.floor", "moments", "--max-s", "3"], "floor moments"),
        (["/usr/bin/sleep", "5"], None),
    ],
)
def test_processes_are_named_by_their_console_script_or_floor_role(cmd, name):
    assert process_name(cmd) == name


def test_the_steady_rate_leaves_out_the_start_and_sums_processes_of_one_name():
    """A start-up burst (0.8 CPU s per s, imports) and a pause (0.1): the median interval
    gives the 0.5 the process uses while it runs; two containers' rates add up."""
    cpu = CpuSampler()
    busy = [(0.0, 0.0), (0.5, 0.4), (1.0, 0.45), (1.5, 0.7), (2.0, 0.95), (2.5, 1.2), (3.0, 1.45)]
    cpu.series = {
        1: ("sim", busy),
        2: ("container", [(0.0, 0.0), (0.5, 0.1), (1.0, 0.2)]),
        3: ("container", [(0.0, 1.0), (0.5, 1.1), (1.0, 1.2)]),
        4: ("tracker", [(0.0, 0.0), (0.5, 0.1)]),  # too few samples: no figure
    }
    rates = cpu.steady_rates()
    assert rates == pytest.approx({"sim": 0.5, "container": 0.4})
