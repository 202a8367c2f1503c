"""Build: the typed hot path compiled with mypyc when a C compiler is present, else pure Python.

One source: the compiled modules are the same `.py` files (docs/benchmarks.md, "Compiled
build"). `COAXPILOT_PURE=1`, an editable install (a tree being edited runs its `.py` files),
a missing compiler or a missing mypyc all give the pure build. Everything else (metadata,
packages, scripts) is in pyproject.toml.
"""

from __future__ import annotations

import os
import shutil
import sys
import sysconfig

from setuptools import setup

#: The modules compiled (each must be in pyproject's [tool.mypy] files: tests/unit/test_typing.py).
COMPILED = [
    "vehicle_sim/rigid_body.py",
    "vehicle_sim/ground_contact.py",
    "vehicle_sim/rotor.py",
    "vehicle_sim/actuators.py",
    "vehicle_sim/disturbances.py",
    "vehicle_sim/rng.py",
    "vehicle_sim/sensors.py",
    "vehicle_sim/mag_baro.py",
    "vehicle_sim/geodesy.py",
    "vehicle_sim/gps.py",
    "vehicle_sim/sensor_suite.py",
    "vehicle_sim/battery.py",
    "vehicle_sim/simulator.py",
    "vehicle_sim/link_core.py",
    "autopilot/control/attitude_map.py",
    "autopilot/control/kinematics.py",
    "autopilot/control/command_filter.py",
    "autopilot/control/observers.py",
    "autopilot/control/types.py",
    "autopilot/control/mixer.py",
    "autopilot/control/base.py",
    "autopilot/control/backstepping.py",
    "autopilot/control/ftdo.py",
    "autopilot/control/eso.py",
    "autopilot/control/adaptive.py",
    "autopilot/control/pid.py",
    "autopilot/control/chain.py",
    "simlink/codec.py",
    "simlink/frames.py",
    "simlink/measurement.py",
    "simlink/actuation.py",
    "simlink/channels.py",
    "autopilot/stages.py",
    "autopilot/loop.py",
    "autopilot/sim_client.py",
    "autopilot/commander/state.py",
    "autopilot/commander/failsafe_checks.py",
    "autopilot/commander/tasks.py",
    "autopilot/commander/arming.py",
    "autopilot/commander/ground.py",
    "autopilot/commander/mission_runner.py",
    "autopilot/commander/commander.py",
    "autopilot/commander/failsafe.py",
    "autopilot/commander/failure_detector.py",
    "autopilot/commander/land_detector.py",
    "autopilot/commander/types.py",
    "autopilot/commander/modes.py",
    "autopilot/estimation/quat.py",
    "autopilot/estimation/ekf_core.py",
    "autopilot/estimation/output_predictor.py",
    "autopilot/estimation/ekf.py",
    "autopilot/estimation/ground.py",
    "autopilot/estimation/status.py",
    "autopilot/estimation/reset_blend.py",
    "autopilot/estimation/truth.py",
    "autopilot/estimation/faults.py",
    "autopilot/estimation/vision.py",
    "autopilot/ulog/writer.py",
    "autopilot/ulog/topics.py",
    "gcs_tools/references.py",
    "sitl_tools/scenario_commander.py",
]


def _why_pure() -> str | None:
    if os.environ.get("COAXPILOT_PURE", "") not in ("", "0"):
        return "COAXPILOT_PURE is set"
    if any(a in ("editable_wheel", "develop") for a in sys.argv):
        return "an editable install runs the tree's .py files"
    cc = (sysconfig.get_config_var("CC") or "cc").split()[0]
    if shutil.which(cc) is None:
        return f"no C compiler ({cc})"
    try:
        import mypyc.build  # noqa: F401
    except ImportError:
        return "mypyc is not installed"
    return None


def _ext_modules() -> list:
    if not any(a.startswith(("bdist", "build")) for a in sys.argv):
        return []  # metadata-only passes (egg_info, requirements) need no compile
    why = _why_pure()
    if why is not None:
        print(f"coaxpilot: pure-Python build ({why})", file=sys.stderr)
        return []
    from mypyc.build import mypycify

    print(f"coaxpilot: compiling {len(COMPILED)} hot modules with mypyc", file=sys.stderr)
    return mypycify(COMPILED, opt_level="3")


setup(ext_modules=_ext_modules())
