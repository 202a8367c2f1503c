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
