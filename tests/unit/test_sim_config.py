"""Configuration: the packaged vehicle loads; bad input fails naming file, key and allowed range."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from vehicle_sim.schema import ConfigError
from vehicle_sim.sim_config import load_config, load_config_file
from vehicle_sim.simulator import Simulator
from vehicle_sim.vehicle import load_vehicle

PACKAGED = yaml.safe_load((Path(__file__).parents[2] / "vehicle_sim" / "data" / "glmav.yaml").read_text())


def test_packaged_vehicle_matches_file_and_inertia_scale_is_plant_only() -> None:
    vc = load_vehicle()
    assert vc.body.mass == PACKAGED["body"]["mass"]
    assert vc.body.inertia == tuple(PACKAGED["body"]["inertia"])
    assert vc.rotor.gamma1 == PACKAGED["rotor"]["gamma1"]
    assert vc.actuators.omega_max == PACKAGED["actuators"]["omega_max"]
    cfg = load_config({"inertia_scale": 1.5})
    assert cfg.plant.body.inertia == pytest.approx(tuple(1.5 * j for j in vc.body.inertia))
    assert cfg.vehicle.body.inertia == vc.body.inertia  # the nominal (controller's) model is untouched
    cfg = load_config({"inertia_scale": [1.0, 2.0, 0.5]})
    assert cfg.plant.body.inertia == pytest.approx((vc.body.inertia[0], 2 * vc.body.inertia[1], 0.5 * vc.body.inertia[2]))


def _write_vehicle(tmp_path: Path, mutate) -> Path:
    data = yaml.safe_load(yaml.safe_dump(PACKAGED))
    mutate(data)
    p = tmp_path / "bad_vehicle.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize(
    ("mutate", "key", "allowed"),
    [
        (lambda d: d["actuators"].__setitem__("omega_max", -5.0), "actuators.omega_max", "(0, 10000]"),
        (lambda d: d["actuators"].__setitem__("omega_min", 400.0), "actuators.omega_min", "[0, 340)"),
        (lambda d: d["body"].__setitem__("inertia", [1e-3, 1e-3]), "body.inertia", "list of 3 numbers"),
        (lambda d: d["body"].__setitem__("inertia", [1e-3, "x", 1e-3]), "body.inertia[1]", "(0, 1000]"),
        (lambda d: d["rotor"].__setitem__("sigma_sign", 2), "rotor.sigma_sign", "one of 1, -1"),
        (lambda d: d["rotor"].__setitem__("kapa_alpha", 1.0), "rotor.kapa_alpha", "allowed keys here"),
        (lambda d: d["body"].pop("mass"), "body.mass", "missing required key"),
        (lambda d: d["body"].__setitem__("mass", True), "body.mass", "finite number"),
    ],
)
def test_bad_vehicle_file_names_file_key_and_range(tmp_path: Path, mutate, key: str, allowed: str) -> None:
    p = _write_vehicle(tmp_path, mutate)
    with pytest.raises(ConfigError) as ei:
        load_vehicle(str(p))
    msg = str(ei.value)
    assert msg.startswith(f"{p}: {key}: "), msg
    assert allowed in msg
    assert ei.value.key == key and ei.value.file == str(p)


def test_yaml_syntax_and_missing_file(tmp_path: Path) -> None:
    p = tmp_path / "broken.yaml"
    p.write_text("body: [1, 2\n")
    with pytest.raises(ConfigError, match=rf"^{p}: invalid YAML"):
        load_vehicle(str(p))
    with pytest.raises(ConfigError, match="cannot read file"):
        load_vehicle(str(tmp_path / "nope.yaml"))


@pytest.mark.parametrize(
    ("scenario", "key", "allowed"),
    [
        ({"physics_rate_hz": 10}, "physics_rate_hz", "[50, 100000]"),
        ({"sede": 1}, "sede", "allowed keys here"),
        ({"seed": -1}, "seed", "integer in [0, inf)"),
        ({"inertia_scale": 0}, "inertia_scale", "(0, 100]"),
        ({"initial": {"pos": [0, 0, -1]}}, "initial.pos", "z must be ≥ 0"),
        ({"initial": {"euler": [0, 1.6, 0]}}, "initial.euler", "pitch"),
        ({"initial": {"rotor_speeds": [100, 500]}}, "initial.rotor_speeds[1]", "[0, 340]"),
        ({"initial": {"rotor_speeds": "idle"}}, "initial.rotor_speeds", "one of hover"),
        ({"disturbances": [{"type": "wind", "velocity": [1, 0, 0]}, {"type": "paper_force"},
                           {"type": "paper_moment", "amplitude": [0.3, "big", 0.5]}]},
         "disturbances[2].amplitude[1]", "[-1000, 1000]"),
        ({"disturbances": [{"type": "gale"}]}, "disturbances[0].type", "one of paper_force"),
        ({"disturbances": [{"type": "paper_force", "reading": "newton"}]}, "disturbances[0].reading",
         "one of normalized, physical"),
        ({"disturbances": [{"type": "force_step", "value": [1, 0, 0], "t_start": 5, "t_end": 2}]},
         "disturbances[0].t_end", "(5, inf)"),
        ({"disturbances": [{"type": "gust", "sigma": 1, "lengthscale": 3}]}, "disturbances[0].lengthscale", "allowed keys"),
        ({"disturbances": {"type": "wind"}}, "disturbances", "must be a list"),
        ({"sensors": {"state": {"rate_hz": 300}}}, "sensors.state.rate_hz", "must divide physics_rate_hz"),
        ({"sensors": {"state": {"delay": 0.0005}}}, "sensors.state.delay", "whole number of physics steps"),
        ({"sensors": {"state": {"noise": "paper_d"}}}, "sensors.state.noise", "one of none, paper_c"),
        ({"sensors": {"state": {"noise": {"pos": -0.1}}}}, "sensors.state.noise.pos", "[0, 100]"),
        ({"sensors": {"imu": {"gyro_noise": 50}}}, "sensors.imu.gyro_noise", "[0, 10]"),
    ],
)
def test_bad_scenario_names_key_and_range(scenario: dict, key: str, allowed: str) -> None:
    with pytest.raises(ConfigError) as ei:
        Simulator(scenario, file="case.yaml")
    msg = str(ei.value)
    assert msg.startswith(f"case.yaml: {key}: "), msg
    assert allowed in msg, msg


def test_scenario_file_with_relative_vehicle_and_inline_vehicle_errors(tmp_path: Path) -> None:
    (tmp_path / "v.yaml").write_text(yaml.safe_dump(PACKAGED))
    sc = tmp_path / "sc.yaml"
    sc.write_text(yaml.safe_dump({"vehicle": "v.yaml", "initial": {"pos": [0, 0, 1]}, "seed": 3}))
    sim = Simulator.from_file(str(sc))
    assert sim.cfg.seed == 3 and not sim.landed
    bad = yaml.safe_load(yaml.safe_dump(PACKAGED))
    bad["actuators"]["delta_max"] = 2.0
    with pytest.raises(ConfigError, match=r"^case\.yaml: vehicle: actuators\.delta_max: must be in \(0, 1\.5708\)"):
        load_config({"vehicle": bad}, "case.yaml")
    sc.write_text(yaml.safe_dump({"disturbances": [{"type": "wind"}]}))
    with pytest.raises(ConfigError, match=rf"^{sc}: disturbances\[0\]\.velocity: missing required key"):
        load_config_file(str(sc))


def test_packaged_scenarios_load_and_say_what_they_claim() -> None:
    from vehicle_sim.sim_config import PACKAGED_SCENARIOS, packaged_scenario

    for name in PACKAGED_SCENARIOS:
        cfg = load_config_file(packaged_scenario(name))
        assert cfg.file.endswith(f"scenario_{name}.yaml")
    ab = Simulator.from_file(packaged_scenario("paper_ab"))
    assert ab.pos == (0.0, 0.0, 0.5) and ab.euler[2] == pytest.approx(0.3)
    assert ab.J == pytest.approx(tuple(1.5 * j for j in load_vehicle().body.inertia))
    c = load_config_file(packaged_scenario("paper_c"))
    assert c.state_sensor.noise_pos == (0.1, 0.1, 0.1) and c.state_sensor.noise_rates == (0.01, 0.01, 0.01)
    with pytest.raises(ConfigError, match="unknown scenario"):
        packaged_scenario("paper_z")
