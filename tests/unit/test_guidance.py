"""Guidance: limits respected, C² continuity (also across replans and chains), yaw the short
way, descent, offboard filter behaviour."""

from __future__ import annotations

import math

import pytest

from autopilot.control.types import Reference
from autopilot.guidance import (
    Limits,
    OffboardFilter,
    OffboardTarget,
    plan_descent,
    plan_goto,
    plan_hold,
    wrap_pi,
)
from autopilot.guidance.profiles import Chain, SmoothTrapezoid

DT = 1e-3
LIM = Limits(v_xy=1.5, v_up=1.0, v_down=0.7, a_xy=0.8, a_z=0.6, j_max=3.0, yaw_rate=0.8, yaw_acc=1.5)


def sample(fn, t0, t1, dt=DT):
    n = int(round((t1 - t0) / dt))
    return [(t0 + k * dt, fn(t0 + k * dt)) for k in range(n + 1)]


def check_c2(samples, dt=DT, jerk_max=None):
    """Velocity and acceleration agree with the derivatives of position and velocity, and the
    acceleration never jumps: the discrete signature of a C² trajectory."""
    worst_jerk = 0.0
    for (ta, a), (_tb, b) in zip(samples, samples[1:], strict=False):
        for i in range(3):
            dp = (b.pos[i] - a.pos[i]) / dt
            assert dp == pytest.approx(0.5 * (a.vel[i] + b.vel[i]), abs=2e-3), (ta, i)
            dv = (b.vel[i] - a.vel[i]) / dt
            assert dv == pytest.approx(0.5 * (a.acc[i] + b.acc[i]), abs=5e-3), (ta, i)
            worst_jerk = max(worst_jerk, abs(b.acc[i] - a.acc[i]) / dt)
        dpsi = wrap_pi(b.yaw - a.yaw) / dt
        assert dpsi == pytest.approx(0.5 * (a.yaw_rate + b.yaw_rate), abs=2e-3)
        assert (b.yaw_rate - a.yaw_rate) / dt == pytest.approx(
            0.5 * (a.yaw_acc + b.yaw_acc), abs=5e-3)
    if jerk_max is not None:
        assert worst_jerk <= jerk_max * 1.01 + 1e-9
    return worst_jerk


def test_smooth_trapezoid_limits_and_distance():
    for dist in (0.01, 0.3, 2.0, 25.0):
        p = SmoothTrapezoid.plan(dist, 1.5, 0.8, 3.0)
        s = [p.eval(k * DT) for k in range(int(p.duration / DT) + 2)]
        assert s[-1][0] == pytest.approx(dist, abs=1e-9)
        assert max(x[1] for x in s) <= 1.5 + 1e-9
        assert max(abs(x[2]) for x in s) <= 0.8 + 1e-9
        assert min(x[1] for x in s) >= -1e-12  # never backwards


def test_goto_respects_limits_and_is_c2():
    start = Reference(pos=(0.0, 0.0, 2.0), yaw=0.3)
    tr = plan_goto(0.0, start, (10.0, -4.0, 4.0), -1.0, LIM)
    s = sample(tr.sample, 0.0, tr.t_end + 0.5)
    check_c2(s, jerk_max=LIM.j_max)
    for _, r in s:
        assert math.hypot(r.vel[0], r.vel[1]) <= LIM.v_xy + 1e-9
        assert -LIM.v_down - 1e-9 <= r.vel[2] <= LIM.v_up + 1e-9
        assert math.hypot(r.acc[0], r.acc[1]) <= LIM.a_xy + 1e-9
        assert abs(r.acc[2]) <= LIM.a_z + 1e-9
        assert abs(r.yaw_rate) <= LIM.yaw_rate + 1e-9
    end = tr.sample(tr.t_end)
    assert end.pos == pytest.approx((10.0, -4.0, 4.0)) and end.vel == (0.0, 0.0, 0.0)
    assert end.yaw == pytest.approx(-1.0)
    # straight line: every point on the segment between start and target
    for _, r in s:
        assert r.pos[1] == pytest.approx(-0.4 * r.pos[0], abs=1e-9)


def test_vertical_speed_limit_uses_up_and_down():
    up = plan_goto(0.0, Reference(pos=(0, 0, 0)), (0, 0, 10), None, LIM)
    dn = plan_goto(0.0, Reference(pos=(0, 0, 10)), (0, 0, 0), None, LIM)
    vmax_up = max(up.sample(t).vel[2] for t in [k * 0.01 for k in range(int(up.t_end * 100))])
    vmax_dn = min(dn.sample(t).vel[2] for t in [k * 0.01 for k in range(int(dn.t_end * 100))])
    assert vmax_up == pytest.approx(LIM.v_up, rel=1e-6)
    assert vmax_dn == pytest.approx(-LIM.v_down, rel=1e-6)


def test_replan_while_moving_is_c2_and_brakes_within_limits():
    tr1 = plan_goto(0.0, Reference(pos=(0, 0, 2)), (20.0, 0.0, 2.0), None, LIM)
    t_sw = 6.0
    moving = tr1.sample(t_sw)
    assert moving.vel[0] > 1.0
    tr2 = plan_goto(t_sw, moving, (0.0, 5.0, 3.0), 2.0, LIM)
    assert isinstance(tr2.pos, Chain)

    def joined(t):
        return tr1.sample(t) if t < t_sw else tr2.sample(t)

    s = sample(joined, t_sw - 1.0, tr2.t_end + 0.2)
    check_c2(s, jerk_max=LIM.j_max)
    for _, r in s:
        assert math.hypot(r.acc[0], r.acc[1]) <= LIM.a_xy * 1.001
    assert tr2.sample(tr2.t_end).pos == pytest.approx((0.0, 5.0, 3.0))


def test_hold_from_motion_stops():
    tr = plan_goto(0.0, Reference(pos=(0, 0, 2)), (20.0, 0.0, 2.0), None, LIM)
    moving = tr.sample(5.0)
    h = plan_hold(5.0, moving, LIM)
    s = sample(h.sample, 5.0, h.t_end + 1.0)
    check_c2(s)
    last = s[-1][1]
    assert last.vel == pytest.approx((0, 0, 0), abs=1e-12)
    assert last.pos[0] > moving.pos[0]  # kept going forward while braking, no reversal
    assert min(r.vel[0] for _, r in s) >= -1e-9


def test_yaw_goes_the_short_way_across_pi():
    tr = plan_goto(0.0, Reference(pos=(0, 0, 2), yaw=3.0), (0, 0, 2), -3.0, LIM)
    s = sample(tr.sample, 0.0, tr.t_end + 0.1)
    check_c2(s)
    assert all(r.yaw_rate >= -1e-12 for _, r in s)  # 3.0 → −3.0 through +π: ψ̇ ≥ 0
    assert tr.t_end < 2.0  # 0.28 rad, not 6 rad
    assert wrap_pi(s[-1][1].yaw - (-3.0)) == pytest.approx(0.0, abs=1e-9)


def test_descent_goes_down_forever_at_land_speed():
    tr = plan_descent(0.0, Reference(pos=(1, 2, 5)), LIM, v_land=0.4, slow_z=1.5)
    s = sample(tr.sample, 0.0, 30.0, dt=2e-3)
    check_c2(s, dt=2e-3)
    assert s[-1][1].vel[2] == pytest.approx(-0.4)
    assert s[-1][1].pos[2] < -3.0  # below the ground: pushes thrust down on touchdown
    assert min(r.vel[2] for _, r in s) >= -LIM.v_down - 1e-9
    assert all(r.pos[:2] == (1, 2) for _, r in s)


def test_limits_validation():
    with pytest.raises(ValueError, match="a_xy"):
        Limits(a_xy=0.0)


# ---------------------------------------------------------------------------------- offboard
def run_filter(f, t0, t1, targets=None, dt=2e-3):
    out = []
    n = int(round((t1 - t0) / dt))
    for k in range(1, n + 1):
        t = t0 + k * dt
        if targets is not None:
            tg = targets(t)
            if tg is not None:
                f.set_target(tg)
        out.append((t, f.step(t)))
    return out


def test_offboard_position_step_no_overshoot_and_c2():
    lim = Limits(v_xy=3.0, v_up=1.0, v_down=0.7, a_xy=2.0, a_z=1.0, j_max=10.0)
    f = OffboardFilter(lim, omega=4.0)
    f.reset(0.0, Reference(pos=(0, 0, 2)))
    f.set_target(OffboardTarget(pos=(1.0, 0.0, 2.0)))
    s = run_filter(f, 0.0, 10.0)
    check_c2(s, dt=2e-3, jerk_max=lim.j_max)
    assert max(r.pos[0] for _, r in s) <= 1.0 + 1e-3
    assert s[-1][1].pos[0] == pytest.approx(1.0, abs=1e-3)


def test_offboard_respects_limits_on_big_step():
    lim = Limits(v_xy=1.0, v_up=0.5, v_down=0.5, a_xy=0.5, a_z=0.5, j_max=2.0)
    f = OffboardFilter(lim, omega=6.0)
    f.reset(0.0, Reference(pos=(0, 0, 2)))
    f.set_target(OffboardTarget(pos=(30.0, 0.0, 10.0)))
    s = run_filter(f, 0.0, 20.0)
    assert max(math.hypot(*r.vel[:2]) for _, r in s) <= 1.0 * 1.05
    assert max(r.vel[2] for _, r in s) <= 0.5 * 1.05
    assert max(abs(r.acc[0]) for _, r in s) <= 0.5 + 1e-9


def test_offboard_tracks_circle_stream_with_feedforward():
    lim = Limits(v_xy=5.0, v_up=2.0, v_down=2.0, a_xy=5.0, a_z=5.0, j_max=50.0)
    f = OffboardFilter(lim, omega=5.0)
    R, w = 2.0, 0.5

    def circle(t):
        return OffboardTarget(
            pos=(R * math.cos(w * t), R * math.sin(w * t), 2.0),
            vel=(-R * w * math.sin(w * t), R * w * math.cos(w * t), 0.0),
            acc=(-R * w * w * math.cos(w * t), -R * w * w * math.sin(w * t), 0.0),
        )

    f.reset(0.0, Reference(pos=(R, 0.0, 2.0)))
    stream = {}

    def targets(t):  # a 20 Hz stream, held between messages
        k = int(t * 20)
        if k not in stream:
            stream[k] = circle(k / 20)
            return stream[k]
        return None

    s = run_filter(f, 0.0, 30.0, targets)
    check_c2(s, dt=2e-3)
    err = [math.dist(r.pos, circle(t).pos) for t, r in s if t > 10.0]
    assert max(err) < 0.01  # setpoints extrapolated between the 20 Hz messages


def test_offboard_velocity_only_and_yaw_rate():
    f = OffboardFilter(Limits(v_xy=3.0, a_xy=2.0, j_max=10.0), omega=4.0)
    f.reset(0.0, Reference(pos=(0, 0, 2), yaw=0.0))
    f.set_target(OffboardTarget(vel=(1.0, 0.0, 0.0), yaw_rate=0.3))
    s = run_filter(f, 0.0, 10.0)
    check_c2(s, dt=2e-3)
    last = s[-1][1]
    assert last.vel[0] == pytest.approx(1.0, abs=1e-3)
    assert last.yaw_rate == pytest.approx(0.3, abs=1e-3)
    assert last.pos[2] == pytest.approx(2.0, abs=1e-6)


def test_offboard_target_validation():
    with pytest.raises(ValueError, match="nothing"):
        OffboardTarget()
    with pytest.raises(ValueError, match="finite"):
        OffboardTarget(pos=(0.0, math.nan, 1.0))


def test_settled_reference_is_shared_and_equals_the_evaluated_one():
    """After both parts settle, `sample` hands out one Reference: the same values `_eval` gives
    at every later tick (bit for bit), for every planner and start state; a landing descent
    (constant velocity forever) never settles."""
    starts = [
        Reference((0.0, 0.0, 1.0)),
        Reference((0.3, -0.2, 1.5), (0.4, -0.3, 0.2), (0.1, 0.05, -0.2), 0.5, 0.3, 0.1),
        Reference((-1.0, 2.0, 0.5), (0.0, 0.0, -0.5), (0.0, 0.0, 0.0), -3.0, -0.6, 0.0),
    ]
    k_t0 = 7  # a start time that is no multiple of the tick
    for i, ref in enumerate(starts):
        t0 = k_t0 * 0.37 + i
        trajs = [plan_goto(t0, ref, (2.0, -1.0, 2.5), 1.2, LIM), plan_goto(t0, ref, (0.3, 0.1, 1.0), None, LIM),
                 plan_hold(t0, ref, LIM), plan_hold(t0, ref, LIM, yaw=-2.5)]
        for tr in trajs:
            assert math.isfinite(tr._settle_t) and tr._settle_t >= tr.t_end
            ts = [tr.t_end - 0.01 + k * 0.002 for k in range(600)]
            got = [tr.sample(t) for t in ts]
            want = [tr._eval(t) for t in ts]
            assert got == want
            late = [r for t, r in zip(ts, got, strict=True) if t >= tr._settle_t]
            assert len(late) > 500 and all(r is late[0] for r in late)
    descent = plan_descent(1.0, starts[1], LIM, 0.3)
    assert descent._settle_t == math.inf and descent.sample(99.0) is not descent.sample(99.0)
