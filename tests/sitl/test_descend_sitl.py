"""Descend after a GPS loss at height (issue 31; docs/safety.md row "local position lost"), two
processes over real UDP: `coax-sitl` on its defaults (the EKF on the rtk sensors), armed and taken
off to 20 m as QGroundControl does, then MAV_CMD_INJECT_FAILURE GPS off as MAVSDK's
failure_injection.py sends it. PX4 (and this autopilot) dead-reckon for EKF2_NOAID_TOUT, then fly
Descend: level, MPC_LAND_SPEED on the height estimate, and disarm on the ground. Checked from the
flight's ULog: vehicle_status.nav_state 12 flown, and the truth
(vehicle_local_position_groundtruth) landed near where the GPS was lost; the HEARTBEAT says
AUTO / LAND throughout, as PX4's.

Before Descend, the Land the GPS-loss row chose flew the position loop on the dead-reckoned
estimate and landed ≈ 70 m from where the GPS went off."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from support.sitl_support import (
    Proc,
    gcs_port_args,
    pick_instance,
    set_int_as_mavsdk,
    sitl_endpoints,
)
from support.ulog_truth import the_ulog, tlog_texts

from gcs_tools.client import VehicleClient

from pymavlink.dialects.v20 import development as M  # isort: skip

pyulog = pytest.importorskip("pyulog")
pytestmark = pytest.mark.sitl

ALT = 20.0
#: [m] horizontally, the truth's touchdown from where the GPS went off. Not "a few metres": 2.6 to
#: 14.6 m in seven flights (the tilt nothing observes without GPS, docs/safety.md "Descend"); the
#: bound catches the runaway the level trim and Land's speeds removed (118 m, 191 m)
DRIFT_MAX = 25.0
#: the simulator seeds flown (DESCEND_SEEDS=1,2,3 for the figure of docs/safety.md)
SEEDS = tuple(int(x) for x in os.environ.get("DESCEND_SEEDS", "1").split(","))


def descend_flight(d, seed: int, params: dict[str, float] | None = None) -> str:
    """One flight at `seed` (with `params` set first): take off to ALT, GPS off, wait for the
    disarm; its ULog."""
    n = pick_instance(70)
    p = Proc(["-m", "sitl_tools.sitl", "--instance", str(n), *gcs_port_args(n), "--speed", "0",
              "--seed", str(seed), "--log-level", "WARNING", "--log-dir", str(d / "logs")],
             str(d / "sitl.log"), cwd=str(d))
    ep = sitl_endpoints(n)
    c = VehicleClient(f"udpout:127.0.0.1:{ep.api_local}", ep.sysid, timeout=10)
    try:
        c.connect(60.0)
        c.wait_ready_to_arm(60.0)
        assert set_int_as_mavsdk(c, "SYS_FAILURE_EN", 1)[1] == 1
        for name, value in (params or {}).items():
            c.param_set(name, value)
        c.arm()
        c.takeoff(ALT)
        c.wait_until(lambda tm: tm.mode == "Hold" and tm.alt_rel > ALT - 0.3, 120, "the take-off")
        c.pump(2.0)
        r = c.command(M.MAV_CMD_INJECT_FAILURE, M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_OFF, 0,
                      check=False)
        assert r == M.MAV_RESULT_ACCEPTED, r
        c.wait_until(lambda tm: not tm.armed, 300, "Descend landed and disarmed")
        c.pump(1.0)  # (the disarm's records reach the log)
    finally:
        c.close()
        p.signal(15)
        try:
            p.wait(15)
        finally:
            p.kill()
    return the_ulog(os.path.join(str(d), "logs"))


def ulog_figures(ulg: str) -> dict[str, float]:
    """From one flight's ULog: the truth where the GPS was lost (the first sample of the
    estimator's dead reckoning) and where it came to rest; nav_state 12's time; the disarm."""
    u = pyulog.ULog(ulg)
    tru = u.get_dataset("vehicle_local_position_groundtruth").data
    vs = u.get_dataset("vehicle_status").data
    t12 = vs["timestamp"][vs["nav_state"] == 12]
    assert len(t12), f"{ulg}: nav_state 12 (Descend) never flown: {sorted(set(vs['nav_state']))}"
    texts = tlog_texts(ulg)
    lost = [i for i, s in enumerate(texts) if "position aiding lost" in s.lower()]
    assert lost, texts
    # the GPS went off ≈ EKF2_NOAID_TOUT (5 s) before Descend; the truth barely moves in a
    # hover before it, so the truth 6 s before Descend is where the GPS was lost
    t_off = t12[0] - 6_000_000
    i0 = int(np.searchsorted(tru["timestamp"], t_off))
    x0, y0 = float(tru["x"][i0]), float(tru["y"][i0])
    x1, y1, z1 = float(tru["x"][-1]), float(tru["y"][-1]), float(tru["z"][-1])
    armed = vs["arming_state"][-1]
    return {"drift": math.hypot(x1 - x0, y1 - y0), "z_end": z1, "alt_lost": float(-tru["z"][i0]),
            "descend_s": (t12[-1] - t12[0]) * 1e-6, "disarmed": float(armed != 2),
            "said_descend": float(any("Descend" in s for s in texts))}


@pytest.mark.parametrize("seed", SEEDS)
def test_gps_off_at_20_m_descends_near_where_it_was_and_disarms(tmp_path, seed):
    f = ulog_figures(descend_flight(tmp_path, seed))
    print(f"descend seed {seed}: drift {f['drift']:.2f} m from where the GPS went off at "
          f"{f['alt_lost']:.1f} m, {f['descend_s']:.1f} s in Descend, end z {f['z_end']:.2f} m")
    assert f["alt_lost"] > ALT - 1.0, f
    assert f["said_descend"], f
    assert abs(f["z_end"]) < 0.3, f  # on the ground (NED)
    assert f["drift"] < DRIFT_MAX, f
