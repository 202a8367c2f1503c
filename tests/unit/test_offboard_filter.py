"""The offboard filter and the stream time scaling, offline: a smooth stream past the planner's
acceleration limit is followed as sent, a 5 m step is smoothed without overshoot, a stream past
the airframe's envelope is slowed along its path, and `coax-gcs traj`'s path check."""

from __future__ import annotations

import math

import pytest

from autopilot.control.types import Reference
from autopilot.guidance import Limits, OffboardFilter, OffboardTarget
from autopilot.guidance.stream_timing import (
    StreamEnvelope,
    StreamRetimer,
    StreamSample,
    airframe_accelerations,
)
from gcs_tools import traj_limits as tl
from gcs_tools import trajectories as tr

# the commander's defaults (MPC_XY_VEL_MAX, MPC_ACC_HOR, MPC_JERK_MAX, ...)
LIM = Limits(v_xy=3.0, v_up=1.0, v_down=0.7, a_xy=0.8, a_z=0.8, j_max=3.0, yaw_rate=0.8, yaw_acc=1.5)
A_XY, A_Z = airframe_accelerations(0.5, 2.0, 0.5)  # CTL_TILT_MAX 0.5 rad, T/W 2, OFB_ACC_FRAC 0.5
ENV = StreamEnvelope(3.0, 1.0, 0.7, A_XY, A_Z)
PARAMS = {"CTL_TILT_MAX": 0.5, "OFB_ACC_FRAC": 0.5, "MPC_XY_VEL_MAX": 3.0,
          "MPC_Z_VEL_MAX_UP": 1.0, "MPC_Z_VEL_MAX_DN": 0.7}


def _nwu(v):
    return (v[0], -v[1], -v[2])


def fly_stream(traj: tr.NedTrajectory, t_end: float, retimer: StreamRetimer | None = None,
               rate_hz: float = 30.0):
    """The filter (and optionally the retimer) fed `traj` at rate_hz; its end held after."""
    f = OffboardFilter(LIM, 4.0)
    p0 = _nwu(traj.sample(0.0).pos)
    f.reset(0.0, Reference(pos=p0))
    out, t, nxt = [], 0.0, 0.0
    while t < t_end:
        if t >= nxt:
            nxt += 1.0 / rate_hz
            sp = traj.sample(t)
            s = StreamSample(t, _nwu(sp.pos), _nwu(sp.vel), _nwu(sp.acc))
            if retimer is not None:
                s = retimer.push(s)
            f.set_target(OffboardTarget(s.pos, s.vel, s.acc), t)
        t += 0.002
        out.append((t, f.step(t)))
    return out


def test_smooth_stream_past_the_planner_acceleration_is_followed_as_sent():
    """r = 3 m, T = 12 s: a = 0.82 m/s² > MPC_ACC_HOR 0.8 (the cliff of issue 20): followed
    within a centimetre, no wander."""
    traj = tr.curve("circle", (0.0, 0.0, -3.0), 0.0, 3.0, 12.0, 24.0)
    run = fly_stream(traj, 24.0)
    err = max(math.dist(r.pos, _nwu(traj.sample(t).pos)) for t, r in run)
    assert err < 0.02


def test_five_metre_step_settles_without_overshoot():
    f = OffboardFilter(LIM, 4.0)
    f.reset(0.0, Reference(pos=(0.0, 0.0, 3.0)))
    f.set_target(OffboardTarget(pos=(5.0, 0.0, 3.0)), 0.0)
    xs, t, settle = [], 0.0, None
    while t < 20.0:
        t += 0.002
        r = f.step(t)
        xs.append(r.pos[0])
        assert abs(r.acc[0]) <= LIM.a_xy + 1e-9 and abs(r.vel[0]) <= LIM.v_xy + 1e-9
        if abs(r.pos[0] - 5.0) > 0.05:
            settle = t
    assert max(xs) <= 5.0 * 1.10
    assert max(xs) <= 5.0 + 1e-6  # in fact none
    assert settle is not None and settle < 8.0


def test_gap_in_a_moving_stream_is_held_not_flown_on():
    f = OffboardFilter(LIM, 4.0)
    f.reset(0.0, Reference(pos=(0.0, 0.0, 3.0)))
    f.set_target(OffboardTarget(pos=(0.0, 0.0, 3.0), vel=(1.0, 0.0, 0.0)), 0.0)
    r = None
    for k in range(1, 5001):  # 10 s without a new message
        r = f.step(k * 0.002)
    assert r is not None and abs(r.vel[0]) < 1e-3 and r.pos[0] == pytest.approx(1.0, abs=0.05)


def test_feasible_stream_passes_the_retimer_untouched():
    rt = StreamRetimer(ENV)
    traj = tr.curve("circle", (0.0, 0.0, -3.0), 0.0, 3.0, 12.0, 12.0)
    for k in range(200):
        sp = traj.sample(k / 30.0)
        s = StreamSample(k / 30.0, _nwu(sp.pos), _nwu(sp.vel), _nwu(sp.acc))
        assert rt.push(s) is s
    assert not rt.limited


def test_stream_past_the_envelope_is_slowed_along_its_path():
    """circle r = 5 m, T = 4 s (v 7.9 m/s, a 12.3 m/s²): the reference stays on the path, its
    speed and acceleration come down to the envelope, and it runs late instead."""
    traj = tr.curve("circle", (0.0, 0.0, -3.0), 0.0, 5.0, 4.0, 8.0)
    rt = StreamRetimer(ENV)
    run = fly_stream(traj, 30.0, rt)
    path = [_nwu(traj.sample(k * 0.01).pos) for k in range(801)]
    off = max(min(math.dist(r.pos, q) for q in path) for _t, r in run[::25])
    assert off < 0.1
    late = [(t, r) for t, r in run if t > 3.0]
    assert max(math.hypot(r.vel[0], r.vel[1]) for _t, r in late) <= ENV.v_xy * 1.05
    assert max(math.hypot(r.acc[0], r.acc[1]) for _t, r in late) <= ENV.a_xy * 1.1
    assert math.dist(run[-1][1].pos, path[-1]) < 0.05  # and it got to the end, at rest
    assert math.hypot(*run[-1][1].vel[:2]) < 0.01


def test_path_check_names_the_limit_and_the_numbers():
    env = tl.VehicleEnvelope.from_params(PARAMS, 2.0)
    ok = tr.curve("circle", (0.0, 0.0, -3.0), 0.0, 3.0, 12.0, 24.0)
    assert tl.refusal("circle", tl.excesses(tl.PathDemand.of(ok), env)) is None
    bad = tr.curve("circle", (0.0, 0.0, -3.0), 0.0, 5.0, 4.0, 4.0)
    line = tl.refusal("circle", tl.excesses(tl.PathDemand.of(bad), env))
    assert line is not None and "\n" not in line
    assert "horizontal acceleration 12.34 m/s² > 2.68 m/s²" in line and "CTL_TILT_MAX" in line
    assert "horizontal speed 7.85 m/s > 3.00 m/s (MPC_XY_VEL_MAX)" in line and "--force" in line


def test_csv_check_uses_the_tables_spline(tmp_path):
    env = tl.VehicleEnvelope.from_params(PARAMS, 2.0)
    fast = tmp_path / "fast.csv"  # 8 m east in 2 s: a spline far past 3 m/s
    fast.write_text("t,x,y,z\n0,0,0,3\n1,0,4,3\n2,0,8,3\n")
    found = tl.excesses(tl.PathDemand.of(tr.from_csv(str(fast))), env)
    assert found and found[0].what in ("v_xy", "a_xy")
    slow = tmp_path / "slow.csv"
    slow.write_text("t,x,y,z\n0,0,0,3\n10,0,4,3\n20,0,8,3\n")
    assert tl.excesses(tl.PathDemand.of(tr.from_csv(str(slow))), env) == []
