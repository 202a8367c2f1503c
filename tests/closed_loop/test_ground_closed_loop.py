"""Landings and crashes flown through the real autopilot against the ground-contact physics
(vehicle_sim/ground_contact.py, docs/model.md#ground-contact-ours)."""

from __future__ import annotations

import argparse
import json

import pytest
import yaml
from support.flight import Flight

from sitl_tools.runner import cmd_run
from sitl_tools.scenario import find_scenario
from vehicle_sim.schema import load_yaml


@pytest.mark.slow
def test_landing_touches_down_in_tens_of_ms_without_a_crash() -> None:
    f = Flight()
    f.take_off(2.0)
    f.run(1.0)
    gc = f.sim._gc
    assert gc is not None and gc.touching == 0 and f.sim.pos[2] > 1.5
    touch: list[float] = []  # t and vz at the first contact, then t at the bottom of the compression

    def watch(fl: Flight) -> None:
        if not touch and gc.touching:
            touch.extend((fl.sim.t, fl.sim.vel[2]))
        elif len(touch) == 2 and fl.sim.vel[2] >= 0.0:
            touch.append(fl.sim.t)

    assert f.cmdr.land().accepted
    t0 = f.t
    while f.cmdr.armed and f.t - t0 < 40.0:
        f.run(0.02, watch)
    assert not f.cmdr.armed and len(touch) == 3
    t_touch, vz, t_bottom = touch
    assert -1.0 < vz < -0.1  # the final descent speed (MPC_LAND_SPEED 0.4 m/s), not a drop
    assert 0.005 < t_bottom - t_touch < 0.06  # the legs stop the descent in tens of ms
    assert f.sim.crash == "" and f.sim.crash_t is None
    f.run(1.0)
    assert f.sim.landed and f.sim.asleep


def _run_json(tmp_path, data: dict) -> dict:
    path = tmp_path / "scn.yaml"
    path.write_text(yaml.safe_dump(data))
    out: list[str] = []
    args = argparse.Namespace(file=str(path), processes=False, json=True, out=None, controller=None,
                              no_plots=True)
    assert cmd_run(args, echo=out.append) == 0
    return json.loads(out[-1])


@pytest.mark.slow
def test_run_json_reports_a_crash_and_its_time(tmp_path) -> None:
    """Both rotors lose all thrust at 1 s, 3 m up: the fall (≈ 0.8 s) ends in an impact at
    ≈ 7.7 m/s, which `coax-sitl run --json` reports; the same flight without the failure not."""
    data = dict(load_yaml(find_scenario("paper_b")))
    data.update(duration=3.0, initial={"pos": [0.0, 0.0, 3.0], "euler": [0.0, 0.0, 0.3]},
                reference={"type": "setpoint", "pos": [0.0, 0.0, 3.0], "yaw": 0.0},
                metrics={"window": [0.0, 3.0], "settle_band": 0.05})
    calm = _run_json(tmp_path, data)
    assert calm["crashed"] is False and calm["crash_time_s"] is None and calm["crash_reason"] is None
    data["failures"] = [{"type": "rotor_efficiency", "rotor": r, "efficiency": 0.0, "t_start": 1.0}
                        for r in (1, 2)]
    m = _run_json(tmp_path, data)
    assert m["crashed"] is True and m["crash_reason"].startswith("impact at")
    assert 1.7 < m["crash_time_s"] < 2.0
