"""The EKF's share of an offboard stream's tracking (docs/estimation.md, "Offboard streams"):
`coax-gcs traj line --north 6 --speed 1.5` flown in process, the stream handed to the commander
at 30 Hz of the vehicle's clock (no wall clock, no UDP), once on the full state (ideal sensors)
and once on the EKF (rtk): the same tracking, the estimate within millimetres along the track."""

from __future__ import annotations

import math

import pytest
from support.flight import Flight

from autopilot.commander import FlightMode
from autopilot.estimation.params import RTK_TUNING
from gcs_tools import trajectories as tr

RATE_HZ = 30.0  # coax-gcs traj's default --rate


def _nwu(v):
    return (v[0], -v[1], -v[2])


def _fly_line(scenario: dict | None, estimator: str, params: dict | None = None) -> dict[str, float]:
    """RMS over the line of (what the loop flew on − stream), (truth − stream), (flown on − truth),
    each 3-D and along the track (x)."""
    f = Flight(scenario, estimator=estimator, params=params)
    c = f.cmdr
    f.take_off(3.0, wait=1.8)
    f.run(3.0)
    m = f.ap.measurement
    start = _nwu(m.pos)  # NED, as the tool reads it from LOCAL_POSITION_NED
    traj = tr.line(start, (6.0, start[1], -3.0), -m.euler[2], 1.5)
    st: dict = {"next": 0.0, "on": None, "t0": None}
    rows: list[tuple] = []

    def each(fl: Flight) -> None:
        t = fl.t
        if st["t0"] is None:
            st["t0"] = t
        ts = t - st["t0"]
        if ts >= st["next"]:  # the stream: the path's start until Offboard, then on its clock
            st["next"] += 1.0 / RATE_HZ
            sp = traj.sample(0.0 if st["on"] is None else ts - st["on"])
            c.offboard_setpoint(t, _nwu(sp.pos), _nwu(sp.vel), _nwu(sp.acc), -sp.yaw)
            if st["on"] is None and ts > 0.3:  # streamed first, as PX4 requires
                assert c.set_mode(FlightMode.OFFBOARD).accepted
                st["on"] = ts
        if st["on"] is not None and ts - st["on"] <= traj.duration:
            ref = _nwu(traj.sample(ts - st["on"]).pos)
            rows.append((fl.ap.measurement.pos, fl.sim.pos, ref))

    f.run(traj.duration + 1.0, each=each)

    def rms(i: int, j: int, axis: int | None = None) -> float:
        if axis is None:
            return math.sqrt(sum(math.dist(r[i], r[j]) ** 2 for r in rows) / len(rows))
        return math.sqrt(sum((r[i][axis] - r[j][axis]) ** 2 for r in rows) / len(rows))

    return {"flown": rms(0, 2), "true": rms(1, 2), "true_along": rms(1, 2, 0), "est": rms(0, 1),
            "est_along": rms(0, 1, 0)}


@pytest.mark.slow
def test_the_ekf_adds_nothing_along_an_offboard_line():
    full = _fly_line(None, "truth")
    # on the rtk receiver with the RTK tuning (RTK_TUNING: with PX4's standard-receiver floor
    # EKF2_GPS_P_NOISE 0.5 the estimate error along the track was 1.17 cm on 12-24)
    ekf = _fly_line({"sensors": {"suite": "realistic", "gps": "rtk"}}, "ekf", dict(RTK_TUNING))
    # measured on 12-17: full state 0.054 m; EKF 0.053 flown on, 0.060 true (0.054 along the
    # track), estimate error 2.3 cm (height and cross-track), 0.45 cm along the track
    assert ekf["flown"] <= full["flown"] + 0.01, (ekf, full)
    assert ekf["true_along"] <= full["true_along"] + 0.01, (ekf, full)
    assert ekf["est_along"] < 0.01, ekf
    assert ekf["true"] <= full["true"] + 0.03, (ekf, full)
