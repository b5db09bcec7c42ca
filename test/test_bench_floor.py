"""The floor chain (source -> moments -> joints -> receiver) runs and delivers its frames."""

import os

from bench.floor import measure_floor


def test_floor_chain_receives_at_least_90_percent_of_frames():
    # the test session's conftest gives each run its own domain; discovery stays on this host
    r = measure_floor(200.0, 2.0, int(os.environ["ROS_DOMAIN_ID"]))
    assert r["sent"] == 400
    assert r["received"] >= 0.9 * r["sent"]
    assert r["lost"] <= 0.1 * r["sent"]
    assert 0.0 < r["p50_ms"] <= r["p99_ms"] <= r["max_ms"]
