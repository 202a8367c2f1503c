"""The hot-path modules listed in pyproject's [tool.mypy] stay clean under `mypy --strict`.

Why a test: the compiled build (mypyc) unboxes only what is typed; an untyped helper in the
physics step made it slower than pure Python in a trial (docs/benchmarks.md).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_hot_path_is_strictly_typed():
    cp = subprocess.run([sys.executable, "-m", "mypy", "--no-incremental"], cwd=ROOT,
                        capture_output=True, text=True, timeout=280)
    assert cp.returncode == 0, cp.stdout + cp.stderr
    assert "Success" in cp.stdout, cp.stdout


def _compiled() -> list[str]:
    """setup.py's COMPILED, as bench/build_variants.py reads it (the file's head, before any def)."""
    ns: dict[str, object] = {"__file__": str(ROOT / "setup.py")}
    exec((ROOT / "setup.py").read_text().split("\ndef ")[0], ns)
    return list(ns["COMPILED"])


def test_the_compiled_modules_are_the_strict_list_but_the_typed_only():
    """One list: setup.py compiles pyproject's [tool.mypy] files except [tool.coaxpilot]
    typed-only; every entry of either exists (a stale name fails here), and the hot path's
    anchors are compiled."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]
    files, typed_only = cfg["mypy"]["files"], cfg["coaxpilot"]["typed-only"]
    compiled = _compiled()
    for mod in compiled + typed_only:
        assert (ROOT / mod).is_file(), mod
        assert any(mod == f or mod.startswith(f.rstrip("/") + "/") for f in files), mod
    assert not set(compiled) & set(typed_only)
    for hot in ("vehicle_sim/simulator.py", "autopilot/loop.py", "simlink/codec.py",
                "simlink/geodesy.py", "autopilot/estimation/quat.py"):
        assert hot in compiled, hot
