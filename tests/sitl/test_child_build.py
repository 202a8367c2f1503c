"""Every process coax-sitl starts runs the build coax-sitl runs, whatever the working directory.

Before (issue 30): the children were `python -m MODULE`, which puts the cwd first on sys.path,
so from the checkout they imported the source tree (pure Python) while coax-sitl ran the
compiled install. Here the cwd holds a decoy copy of the packages whose import raises: the
parent (started as the `coax-sitl` console script is, the cwd not on its path) imports the real
ones; each child must too. `coax-sitl --version` asks each child which build it imports.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from support.sitl_support import gcs_port_args, pick_instance

from sitl_tools.scenario import find_scenario, load_scenario_file

# what the `coax-sitl` console script runs: the cwd is not on its path
PARENT = "import sys; del sys.path[0]; from sitl_tools.sitl import main; sys.exit(main(sys.argv[1:]))"
DECOYS = ("autopilot", "vehicle_sim", "simlink", "sitl_tools", "gcs_tools")
LINE = re.compile(r"^(?P<prog>[\w-]+): (?P<kind>compiled|pure) build \((?P<n>\d+) of \d+ imported "
                  r"modules compiled\) from (?P<roots>.+)$")


@pytest.fixture()
def decoy_cwd(tmp_path: Path) -> Path:
    """A directory with another `autopilot/` (and the rest), as a checkout beside an install."""
    for name in DECOYS:
        (tmp_path / name).mkdir()
        (tmp_path / name / "__init__.py").write_text(
            f"raise ImportError('the decoy {name} in the working directory was imported')\n")
    return tmp_path


def _coax_sitl(cwd: Path, *args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run([sys.executable, "-c", PARENT, *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout, check=False)


def test_version_names_each_childs_build_the_parents(decoy_cwd):
    cp = _coax_sitl(decoy_cwd, "--version")
    assert cp.returncode == 0, cp.stderr[-2000:]
    lines = cp.stdout.strip().splitlines()
    installed = lines[0]  # the installed files (sitl_tools.build), as before
    got = {m["prog"]: m for m in map(LINE.match, lines[1:]) if m}
    assert sorted(got) == ["coax-autopilot", "coax-scenario-pilot", "coax-sim", "coax-sitl"], lines
    parent = got["coax-sitl"]
    assert str(decoy_cwd) not in parent["roots"], parent["roots"]
    for prog, m in got.items():
        assert (m["kind"], m["roots"]) == (parent["kind"], parent["roots"]), (prog, lines)
    assert (parent["kind"] == "compiled") == (", compiled build" in installed), lines
    if os.environ.get("COAXPILOT_EXPECT_COMPILED") == "1":
        assert all(m["kind"] == "compiled" and int(m["n"]) > 0 for m in got.values()), lines


def test_sitl_started_beside_a_decoy_tree_flies_the_parents_build(decoy_cwd):
    """`coax-sitl start` (the launcher's two children) ends 0 after its --duration."""
    n = pick_instance(140)
    cp = _coax_sitl(decoy_cwd, "--speed", "0", "--duration", "1", "--instance", str(n),
                    *gcs_port_args(n), "--log-dir", str(decoy_cwd / "logs"))
    assert "decoy" not in cp.stderr, cp.stderr[-2000:]
    assert cp.returncode == 0, cp.stderr[-2000:]


def test_two_process_run_beside_a_decoy_tree_flies_the_parents_build(decoy_cwd):
    """`coax-sitl run --processes` (the runner's simulator and scenario pilot)."""
    d = dict(load_scenario_file(find_scenario("paper_c")).data)
    d.update(name="short_c", duration=2.0, metrics={"window": [1.0, 2.0]})
    f = decoy_cwd / "short_c.yaml"
    f.write_text(yaml.safe_dump(d), encoding="utf-8")
    cp = _coax_sitl(decoy_cwd, "run", str(f), "--processes", "--json")
    assert "decoy" not in cp.stderr, cp.stderr[-2000:]
    assert cp.returncode == 0, cp.stderr[-2000:]
    assert '"realtime_factor"' in cp.stdout.strip().splitlines()[-1]
