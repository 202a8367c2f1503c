"""Parameter defaults an airframe / sensor profile replaces (PX4's `param set-default`): the
registry's `set_default`, coax-autopilot's --param-default, and coax-sitl's choice of them per
sensor profile (`rtk`: RTK_TUNING, docs/parameters.md)."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from autopilot.app import build_autopilot, parse_param_defaults
from autopilot.estimation.params import RTK_TUNING
from autopilot.params import ParamError, ParamRegistry
from sitl_tools.launcher import profile_param_defaults


def test_set_default_moves_the_value_only_when_it_was_at_the_default(tmp_path):
    reg = ParamRegistry()
    reg.define("A_X", float, 1.0, 0.0, 10.0)
    reg.define("A_Y", float, 1.0, 0.0, 10.0)
    reg.set("A_Y", 3.0)  # a user's value
    reg.set_default("A_X", 2.0)
    reg.set_default("A_Y", 2.0)
    assert reg.get("A_X") == 2.0 and reg.spec("A_X").default == 2.0
    assert reg.get("A_Y") == 3.0  # a set value stays
    reg.reset("A_Y")
    assert reg.get("A_Y") == 2.0  # the reset goes to the new default
    with pytest.raises(ParamError):
        reg.set_default("A_X", 20.0)  # out of range: refused, nothing changed
    assert reg.spec("A_X").default == 2.0
    with pytest.raises(ParamError):
        reg.set_default("NOPE", 1.0)


def test_build_autopilot_takes_the_defaults_into_the_estimator():
    parts = build_autopilot(None, "ftdo", None, 500.0, None, estimator="ekf", param_defaults=RTK_TUNING)
    reg = parts.registry
    assert reg is not None
    assert reg.get_float("EKF2_GPS_P_NOISE") == pytest.approx(0.01)
    assert reg.spec("EKF2_GPS_V_NOISE").default == pytest.approx(0.05)
    plain = build_autopilot(None, "ftdo", None, 500.0, None, estimator="ekf").registry
    assert plain is not None and plain.get_float("EKF2_GPS_P_NOISE") == pytest.approx(0.5)  # PX4's


def test_parse_param_defaults():
    assert parse_param_defaults(["ekf2_gps_p_noise=0.01", "EKF2_GPS_V_NOISE = 0.05"]) == {
        "EKF2_GPS_P_NOISE": 0.01, "EKF2_GPS_V_NOISE": 0.05}
    for bad in ("EKF2_GPS_P_NOISE", "=1", "EKF2_GPS_P_NOISE=x"):
        with pytest.raises(ValueError, match="--param-default"):
            parse_param_defaults([bad])


@pytest.mark.parametrize("arg", ["EKF2_GPS_P_NOISE=abc", "NO_SUCH_PARAM=1", "EKF2_GPS_P_NOISE=99"])
def test_cli_bad_param_default_exits_with_one_line(arg):
    cp = subprocess.run([sys.executable, "-m", "autopilot.app", "--no-gcs", "--no-logs",
                         "--param-default", arg, "--duration", "0.1"],
                        capture_output=True, text=True, timeout=60)
    assert cp.returncode == 2, cp
    lines = cp.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("coax-autopilot: error:"), cp.stderr


@pytest.mark.parametrize(("sensors", "scenario", "expect"), [
    (None, None, RTK_TUNING),  # coax-sitl's default profile is rtk
    ("rtk", None, RTK_TUNING), ("standard", None, {}), ("ideal", None, {}),
    (None, "hover_gps", {}),  # the scenario's own sensors: nothing passed
])
def test_sitl_passes_rtk_tuning_on_the_rtk_profile_only(sensors, scenario, expect):
    a = argparse.Namespace(sensors=sensors, scenario=scenario, estimator="ekf")
    assert profile_param_defaults(a) == expect
