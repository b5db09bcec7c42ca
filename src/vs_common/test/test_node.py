"""vs_common: QoS by name, stamps, guarded callbacks."""

import math

import pytest

from vs_common.callbacks import GuardedCallbacks
from vs_common.qos import profile
from vs_common.stamps import from_stamp, to_stamp


def test_stamps_round_trip():
    for t in (0.0, 1.5, 1797294900.123456789):
        assert from_stamp(to_stamp(t)) == pytest.approx(t, abs=1e-9 * max(1.0, t) + 1e-9)


def test_unknown_qos_profile():
    with pytest.raises(ValueError, match="choices: sensor_data"):
        profile("fastest")


class _Logger:
    def __init__(self):
        self.lines = []

    def error(self, text):
        self.lines.append(text)


class _Probe(GuardedCallbacks):
    def __init__(self):
        self.logger = _Logger()

    def get_logger(self):
        return self.logger


def test_a_failing_callback_is_logged_once_per_second_and_returns():
    probe = _Probe()
    guarded = probe._guard(lambda msg: 1 / 0, "callback on /x")
    assert guarded(object()) is None and guarded(object()) is None
    assert probe.logger.lines == ["callback on /x failed: ZeroDivisionError: division by zero"]
    service = probe._guard(lambda req, resp: math.sqrt(-1), "service /s", service=True)
    response = object()
    assert service(object(), response) is response

