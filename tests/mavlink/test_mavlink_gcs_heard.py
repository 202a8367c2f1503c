"""A ground station beating at 1 Hz of wall time stays heard when the SITL runs faster than real
time: the GCS-loss timer (simulated time) is refreshed while the last beat is fresh on the wall
clock, and runs out once the beats stop."""

from __future__ import annotations

import time

from support.mavlink_harness import connect

from autopilot.mavlink.services import GCS_FRESH_WALL_S


def _gap(v) -> float:
    """Simulated seconds since the commander last counted the GCS as heard."""
    with v.lock:
        return v.sim.t - v.parts.commander.gcs_heard_at


def test_one_hertz_wall_heartbeats_keep_a_fast_sitl_quiet(tmp_path):
    v, (c,) = connect(tmp_path)
    try:
        v.wait_sim(0.5)
        gaps = []
        for _ in range(3):
            c.heartbeat()
            time.sleep(0.9)
            gaps.append(_gap(v))
        t0 = v.sim.t
        time.sleep(0.9)
        sim_per_wall = (v.sim.t - t0) / 0.9
        assert sim_per_wall > 2.0, "the harness must run faster than real time for this test"
        assert max(gaps) < 0.1  # heard at every tick, though 0.9 s wall ≈ many simulated seconds
        time.sleep(GCS_FRESH_WALL_S + 0.5)  # no beat for longer than the freshness window
        assert _gap(v) > 1.0  # now the loss timer runs
    finally:
        v.stop()
