"""Scenario schema (sitl_tools.scenario): errors name the file and key; references are C²."""

from __future__ import annotations

import copy
import math

import pytest

from autopilot.guidance import Limits
from gcs_tools.references import Curve, Phase, SetPoint, Waypoints, Yaw
from sitl_tools.scenario import find_scenario, load_scenario, load_scenario_file, shipped_scenarios
from vehicle_sim.schema import ConfigError

BASE = {
    "duration": 20.0,
    "mismatch": {"inertia_scale": 1.5},
    "initial": {"pos": [0.0, 0.0, 0.5], "euler": [0.0, 0.0, 0.3]},
    "controller": {"name": "ftdo", "rate_hz": 500},
    "reference": {"type": "setpoint", "pos": [1.0, 1.0, 1.0]},
}


def _with(path: str, value):
    d = copy.deepcopy(BASE)
    node = d
    keys = path.split(".")
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = value
    return d


@pytest.mark.parametrize("path,value,key,allowed", [
    ("durtion", 5, "durtion", "allowed keys"),
    ("duration", -1.0, "duration", "(0, 3600]"),
    ("controller.name", "lqr", "controller.name", "ftdo"),
    ("controller.rate_hz", 300.0, "controller.rate_hz", "must divide"),
    ("controller.gains", {"K1": [1, 1, -5]}, "controller.gains", "K1"),
    ("reference.type", "spiral", "reference.type", "helix"),
    ("reference.pos", [1, 1], "reference.pos", "list of 3"),
    ("metrics.window", [15.0, 5.0], "metrics.window", "t0 < t1"),
    ("mismatch.mass_scale", 9.0, "mismatch.mass_scale", "[0.2, 5]"),
    ("actuators", {"omega_maxx": 300}, "actuators.omega_maxx", "omega_max"),
    ("initial.pos", [0, 0, -1], "initial.pos", "z must be ≥ 0"),  # plant side: vehicle_sim's schema
    ("disturbances", [{"type": "paper_force", "reading": "weird"}], "disturbances[0].reading", "normalized"),
])
def test_schema_errors_name_the_file_key_and_allowed_range(path, value, key, allowed):
    with pytest.raises(ConfigError) as ei:
        load_scenario(_with(path, value), "my_scenario.yaml")
    msg = str(ei.value)
    assert msg.startswith("my_scenario.yaml: "), msg
    assert key in msg and allowed in msg, msg


def test_reference_section_rejects_keys_of_other_types():
    d = _with("reference", {"type": "circle", "climb": 0.1})  # climb is a helix key
    with pytest.raises(ConfigError, match=r"reference\.climb: unknown key"):
        load_scenario(d, "s.yaml")


def test_actuator_override_reaches_plant_and_model():
    s = load_scenario(_with("actuators", {"omega_max": 300.0}), "s.yaml")
    assert s.vehicle["actuators"]["omega_max"] == 300.0
    assert s.sim_config.plant.actuators.omega_max == 300.0


def test_mismatch_scales_the_plant_only():
    s = load_scenario(_with("mismatch", {"inertia_scale": 1.5, "mass_scale": 1.2}), "s.yaml")
    nominal = s.vehicle["body"]
    assert s.sim_config.plant.body.mass == pytest.approx(1.2 * nominal["mass"])
    assert s.sim_config.plant.body.inertia[0] == pytest.approx(1.5 * nominal["inertia"][0])  # J scale only


def test_every_shipped_scenario_loads():
    names = shipped_scenarios()
    for want in ("paper_a", "paper_b", "paper_c", "paper_d", "paper_d_noise", "paper_e",
                 "paper_physical", "wind_gust", "helix_limits"):
        assert want in names
    for n in names:
        s = load_scenario_file(find_scenario(n))
        assert s.name == n
        assert s.metrics.window[1] <= s.duration


def test_csv_reference_is_checked_and_interpolated(tmp_path):
    p = tmp_path / "path.csv"
    p.write_text("t,x,y,z\n0,0,0,1\n1,1,0,1\n2,1,1,1\n3,0,1,1.5\n", encoding="utf-8")
    s = load_scenario(_with("reference", {"type": "csv", "file": str(p)}), "s.yaml")
    r = s.reference.sample(2.0)
    assert r.pos == pytest.approx((1.0, 1.0, 1.0))
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,z\n0,0,0,1\n0,1,0,1\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"reference\.file: .*strictly increasing t"):
        load_scenario(_with("reference", {"type": "csv", "file": str(bad)}), "s.yaml")


# -------------------------------------------------------------------------------------------
def _check_c2(ref, t0: float, t1: float, h: float = 1e-4, n: int = 400) -> None:
    """ξ̇d, ξ̈d (and ψ̇d, ψ̈d) agree with central differences of ξd (ψd), and are continuous."""
    prev = None
    for k in range(n + 1):
        t = t0 + (t1 - t0) * k / n
        a, b, c = ref.sample(t - h), ref.sample(t), ref.sample(t + h)
        for i in range(3):
            assert (c.pos[i] - a.pos[i]) / (2 * h) == pytest.approx(b.vel[i], abs=1e-5)
            assert (c.vel[i] - a.vel[i]) / (2 * h) == pytest.approx(b.acc[i], abs=1e-4)
        assert (c.yaw - a.yaw) / (2 * h) == pytest.approx(b.yaw_rate, abs=1e-5)
        assert (c.yaw_rate - a.yaw_rate) / (2 * h) == pytest.approx(b.yaw_acc, abs=1e-4)
        if prev is not None:  # no jumps between samples (C² sampled on a grid)
            dt = (t1 - t0) / n
            for i in range(3):
                assert abs(b.acc[i] - prev.acc[i]) < 50 * dt
        prev = b


@pytest.mark.parametrize("kind", ["helix", "circle", "lemniscate"])
def test_curves_are_c2_through_the_phase_ramp(kind):
    ref = Curve(kind, (0.0, 0.0, 0.5), 1.0, 1.0, 0.05, 0.3, Phase(0.0, 4.0), Yaw(0.3, 0.0, 0.5, 0.5))
    _check_c2(ref, 0.01, 10.0)
    r0 = ref.sample(0.0)
    assert r0.pos == pytest.approx((0.0, 0.0, 0.5)) and r0.vel == pytest.approx((0.0, 0.0, 0.0))


def test_helix_matches_the_spec_case_d_formula():
    w = 0.5
    ref = Curve("helix", (0.0, 0.0, 0.5), 1.0, w, 0.05)
    for t in (0.0, 1.3, 7.0, 33.0):
        r = ref.sample(t)
        assert r.pos == pytest.approx((math.cos(w * t) - 1.0, math.sin(w * t), 0.5 + 0.05 * t))


def test_setpoint_blend_and_waypoints_are_c2():
    _check_c2(SetPoint((1.0, 1.0, 1.0), Yaw(), (0.0, 0.0, 0.5), 5.0), 0.01, 6.0)
    wp = Waypoints.plan([(0.0, 0.0, 1.0), (2.0, 0.0, 1.0), (2.0, 2.0, 1.5)], 1.0, Limits())
    _check_c2(wp, 0.01, 12.0)
    assert wp.sample(100.0).pos == pytest.approx((2.0, 2.0, 1.5))
