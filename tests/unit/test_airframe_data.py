"""The autopilot's own airframe file (autopilot/data/airframe.yaml) describes the same nominal
vehicle as the simulator's (vehicle_sim/data/glmav.yaml): the autopilot does not read the
simulator's data, so the two copies are kept equal here."""

from __future__ import annotations

from importlib import resources

import yaml

from autopilot.app import DEFAULT_AIRFRAME, build_autopilot
from autopilot.control import AirframeModel


def _load(package: str, name: str) -> dict:
    text = resources.files(package).joinpath("data", name).read_text(encoding="utf-8")
    return yaml.safe_load(text)


def test_the_autopilot_airframe_equals_the_simulator_nominal_vehicle():
    ours, sims = _load("autopilot", DEFAULT_AIRFRAME), _load("vehicle_sim", "glmav.yaml")
    for section, keys in ours.items():
        if isinstance(keys, dict):
            for key, value in keys.items():
                assert sims[section][key] == value, f"{section}.{key}"
        else:
            assert sims[section] == keys, section
    assert AirframeModel.from_dict(ours) == AirframeModel.from_dict(sims)


def test_build_autopilot_flies_the_autopilot_airframe_by_default():
    ours = AirframeModel.from_dict(_load("autopilot", DEFAULT_AIRFRAME))
    assert build_autopilot().airframe == ours
