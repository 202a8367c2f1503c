"""The estimate through a landing, two processes over real UDP (docs/estimation.md, "On the
ground"): `coax-sitl` on its defaults (the EKF on the rtk sensors), `coax-gcs arm`, `takeoff 2
--wait`, `goto --wait`, `land --wait`; the flight's ULog compared, `vehicle_local_position`
(what the controller flew on) against `vehicle_local_position_groundtruth`, from lift-off to the
disarm, and LOCAL_POSITION_NED for 5 s after it against the resting truth (the log ends at the
disarm); no "aiding lost" STATUSTEXT.

Before the ground constraints the README's demo ended with "position aiding lost": after
touchdown the estimate ran 2.2 m east and 0.3 m below the ground in 2.5 s."""

from __future__ import annotations

import math
import os
import time

import pytest
from support.gcs_cli import sitl_with_observer
from support.sitl_support import pick_instance
from support.ulog_truth import ERR_MAX, estimate_errors, the_ulog

from autopilot.estimation.params import RTK_TUNING

pyulog = pytest.importorskip("pyulog")
pytestmark = pytest.mark.sitl

SPEED = 0  # as fast as the two processes go (the commands wait on the vehicle, not the clock)


@pytest.fixture()
def sitl(tmp_path):
    yield from sitl_with_observer(tmp_path, pick_instance(61), speed=SPEED)


def test_landing_estimate_stays_on_the_truth(sitl):
    g, d, _p = sitl
    t0 = time.monotonic()
    g.run("takeoff", "2", "--wait")  # arms it (a separate arm first can time out into the
    # pre-flight auto-disarm at the compiled build's 75x real time: a second flight, a second log)
    g.run("goto", "--north", "1.5", "--east", "1", "--alt", "2", "--wait")
    g.run("land", "--wait")
    obs = g.obs
    obs.drain()
    # 5 s of simulated time after the disarm: the estimate the vehicle reports, at rest
    seen: list[tuple[float, tuple[float, float, float]]] = []
    end = time.monotonic() + 30.0
    while time.monotonic() < end and (len(seen) < 2 or seen[-1][0] - seen[0][0] < 5.0):
        for m in obs.pump(0.1):
            if m.get_type() == "LOCAL_POSITION_NED":
                seen.append((m.time_boot_ms * 1e-3, (m.x, m.y, m.z)))
    assert seen and seen[-1][0] - seen[0][0] >= 5.0, len(seen)
    eh, ez, rest = estimate_errors(the_ulog(os.path.join(str(d), "logs")))
    after_h = max(math.hypot(p[0] - rest[0], p[1] - rest[1]) for _t, p in seen)
    after_z = max(abs(p[2] - rest[2]) for _t, p in seen)
    texts = obs.recent_text(0.0)
    print(f"landing estimate error: flight {eh:.3f} m / {ez:.3f} m, 5 s after the disarm "
          f"{after_h:.3f} m / {after_z:.3f} m; {time.monotonic() - t0:.1f} s wall")
    assert not any("aiding lost" in s for s in texts), texts
    assert eh <= ERR_MAX and ez <= ERR_MAX, (eh, ez)
    assert after_h <= ERR_MAX and after_z <= ERR_MAX, (after_h, after_z)
    # flown on the rtk profile's defaults (coax-sitl --param-default RTK_TUNING), not PX4's floors
    for name, value in RTK_TUNING.items():
        out = g.run("param", "get", name).stdout
        assert float(out.split()[-1]) == pytest.approx(value), out
