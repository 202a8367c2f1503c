"""Build: the typed hot path compiled with mypyc when a C compiler is present, else pure Python.

One source: the compiled modules are the same `.py` files (docs/benchmarks.md, "Compiled
build"). `COAXPILOT_PURE=1`, an editable install (a tree being edited runs its `.py` files),
a missing compiler or a missing mypyc all give the pure build. Everything else (metadata,
packages, scripts) is in pyproject.toml.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from setuptools import setup
from setuptools.command.build_ext import build_ext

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
    "autopilot/estimation/mag3d.py",
    "autopilot/ulog/writer.py",
    "autopilot/ulog/topics.py",
    "gcs_tools/references.py",
    "sitl_tools/scenario_commander.py",
]


#: gcc's -O level for the compiled modules (mypyc's default, 3; docs/benchmarks.md, "Compiled build")
OPT_LEVEL = "3"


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
    # multi_file: one C file per module (and mypyc's runtime as its own files) instead of one
    # 14 MB file, which gcc compiled alone on one core; ParallelBuildExt compiles the pieces side
    # by side, and gcc's link-time optimisation inlines across them again as it did inside the
    # one file (without it the simulator step is 2-6 % slower). debug_level 0: no DWARF to
    # generate, compress and install (mypyc's default is -g1). docs/benchmarks.md, "Compiled
    # build": the install time and the speeds, measured.
    exts = mypycify(COMPILED, opt_level=OPT_LEVEL, debug_level="0", multi_file=True)
    lto = _lto_flags()
    for e in exts:
        e.extra_compile_args = [*e.extra_compile_args, *lto[0]]
        e.extra_link_args = [*(e.extra_link_args or []), *lto[1]]
    return exts


def _lto_flags() -> tuple[list[str], list[str]]:
    """gcc's link-time optimisation, its final step on every core: (compile flags, link flags);
    none for another compiler (clang's LTO needs a matching linker plugin)."""
    cc = (sysconfig.get_config_var("CC") or "cc").split()[0]
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return [], []
    if "Free Software Foundation" not in out:
        return [], []
    return ["-flto"], [f"-flto={os.cpu_count() or 1}", f"-O{OPT_LEVEL}"]


class ParallelBuildExt(build_ext):
    """build_ext with every C file compiled on its own core.

    Why: setuptools' `--parallel` spreads whole extensions over threads, but mypyc's output is
    one extension of ~80 C files (plus a small shim per module), whose files one `compile()`
    call compiles in turn. Here each `compile()` is split into one call per source, run in one
    pool of `os.cpu_count()` workers shared by all extensions (themselves built in parallel, so
    the shims' compiles and links overlap the big one's).
    """

    def finalize_options(self) -> None:
        super().finalize_options()
        if not self.parallel:
            self.parallel = os.cpu_count() or 1

    def build_extensions(self) -> None:
        jobs = int(self.parallel)
        serial = self.compiler.compile

        def compile_split(sources: list[str], *args: Any, **kw: Any) -> list[str]:
            # every gcc runs in the pool (at most `jobs` at once); links stay in build_ext's threads
            parts = [pool.submit(serial, [src], *args, **kw) for src in sources]
            return [obj for f in parts for obj in f.result()]

        with ThreadPoolExecutor(max_workers=jobs) as pool:
            self.compiler.compile = compile_split
            try:
                super().build_extensions()
            finally:
                self.compiler.compile = serial


ext_modules = _ext_modules()
setup(ext_modules=ext_modules, cmdclass={"build_ext": ParallelBuildExt} if ext_modules else {})
