"""The command line of a child process that runs the build its parent runs, whatever the cwd.

Why: `python -m autopilot.app` puts the working directory first on the child's `sys.path`, so
`coax-sitl` started in the checkout (the README's `pip install . && coax-sitl demo`) flew the
source tree as pure Python while itself running the compiled install. The child here drops the
working directory from its path and puts first the directories the parent imports the packages
from, then calls the module's `main()` as its console script does (docs/architecture.md,
"Processes"). Not `python -P` (3.11+ only; and a parent run from a source tree on purpose would
then start children on the install).
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

#: The packages a child imports; their locations in the parent are the child's first path entries.
CHILD_PACKAGES = ("autopilot", "vehicle_sim", "simlink", "sitl_tools", "gcs_tools")

# argv: ROOTS (os.pathsep-joined) MODULE ARGS...; `-c` puts '' (the cwd) first on sys.path
_BOOT = ("import sys\n"
         "if sys.path and sys.path[0] == '': del sys.path[0]\n"
         f"roots = [r for r in sys.argv[1].split({os.pathsep!r}) if r not in sys.path]\n"
         "sys.path[0:0] = roots\n"
         "mod = sys.argv[2]\n"
         "sys.argv = [mod, *sys.argv[3:]]\n"
         "import importlib\n"
         "sys.exit(importlib.import_module(mod).main())\n")


def package_roots() -> list[str]:
    """The directories this process imports the project's packages from (normally one: the
    site-packages of the install, or the checkout of an editable install)."""
    roots: list[str] = []
    for name in CHILD_PACKAGES:
        spec = importlib.util.find_spec(name)
        if spec is None or not spec.submodule_search_locations:
            continue
        root = str(Path(next(iter(spec.submodule_search_locations))).parent)
        if root not in roots:
            roots.append(root)
    return roots


def child_command(module: str, *args: str) -> list[str]:
    """`[python, ...]` running `module.main()` with `args`, importing what this process imports."""
    return [sys.executable, "-c", _BOOT, os.pathsep.join(package_roots()), module, *args]


#: The children `coax-sitl` starts, by the name it gives them (launcher and runner).
CHILD_MODULES = (("coax-sim", "vehicle_sim.server"), ("coax-autopilot", "autopilot.app"),
                 ("coax-scenario-pilot", "sitl_tools.scenario_pilot"))


def children_builds(timeout: float = 60.0) -> list[str]:
    """Each child's own answer to `--version` (`simlink.build`), started as the SITL starts it:
    which build it imports and from where; a child that cannot answer gives its error line."""
    lines = []
    for name, module in CHILD_MODULES:
        cp = subprocess.run(child_command(module, "--version"), capture_output=True, text=True,
                            timeout=timeout, check=False)
        out = cp.stdout.strip()
        if cp.returncode != 0 or not out:
            err = (cp.stderr.strip().splitlines() or ["no output"])[-1]
            out = f"{name}: cannot start ({err})"
        lines.append(out)
    return lines
