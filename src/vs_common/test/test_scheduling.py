"""A process's scheduling from VS_RT_PRIORITY: what each value gets, never an exception."""

import json
import os
import subprocess
import sys

import pytest

from vs_common import scheduling
from vs_common.scheduling import realtime_priority

pytestmark = pytest.mark.skipif(not hasattr(os, "SCHED_FIFO"), reason="Linux scheduling")


def test_unset_leaves_the_inherited_policy():
    before = os.sched_getscheduler(0)
    assert realtime_priority(None) == "normal scheduling"
    assert realtime_priority("") == "normal scheduling"
    assert os.sched_getscheduler(0) == before


@pytest.mark.parametrize(
    ("value", "says"),
    [
        ("high", "VS_RT_PRIORITY='high' is not a priority (0 to 99): scheduling unchanged"),
        ("100", "real-time priority 100 not available (0 to 99, Linux): scheduling unchanged"),
        ("-1", "real-time priority -1 not available (0 to 99, Linux): scheduling unchanged"),
    ],
)
def test_a_bad_value_is_one_line_and_changes_nothing(value, says):
    before = os.sched_getscheduler(0)
    assert realtime_priority(value) == says
    assert os.sched_getscheduler(0) == before


def test_not_permitted_falls_back_to_normal_scheduling(monkeypatch):
    def refuse(*_args):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(scheduling.os, "sched_setscheduler", refuse)
    said = realtime_priority("10")
    assert said.startswith("real-time priority 10 not permitted (needs root, CAP_SYS_NICE")
    assert said.endswith(": normal scheduling")


CHILD = """
import json, os, threading
from vs_common.scheduling import realtime_priority
out = {"set": realtime_priority("10"), "policy": os.sched_getscheduler(0)}
seen = {}
t = threading.Thread(target=lambda: seen.update(p=os.sched_getscheduler(0),
                     prio=os.sched_getparam(0).sched_priority))
t.start(); t.join()
out["thread"] = [seen["p"], seen["prio"]]
out["inherited"] = realtime_priority(None)
out["reset"] = realtime_priority("0")
out["after"] = os.sched_getscheduler(0)
print(json.dumps(out))
"""


def test_fifo_applies_to_the_process_and_the_threads_it_starts_where_permitted():
    """In a child process (this one's scheduling stays as it is): SCHED_FIFO 10 for the
    thread and the threads started after it; '0' returns it to SCHED_OTHER."""
    got = json.loads(
        subprocess.run(
            [sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=60, check=True
        ).stdout
    )
    if "not permitted" in got["set"]:
        assert got["policy"] == os.SCHED_OTHER and got["thread"][0] == os.SCHED_OTHER
        pytest.skip("real-time priority not permitted here: the fallback is what was tested")
    assert got["set"] == "real-time priority 10 (SCHED_FIFO)"
    assert got["policy"] == os.SCHED_FIFO and got["thread"] == [os.SCHED_FIFO, 10]
    assert got["inherited"] == "real-time priority 10 (inherited)"
    assert got["reset"] == "normal scheduling" and got["after"] == os.SCHED_OTHER
