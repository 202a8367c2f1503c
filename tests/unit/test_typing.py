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


def test_every_compiled_module_is_in_the_strict_list():
    """setup.py's COMPILED modules are all type-checked (a file or its directory listed)."""
    import ast
    import re

    tree = ast.parse((ROOT / "setup.py").read_text())
    compiled = next(ast.literal_eval(n.value) for n in tree.body if isinstance(n, ast.Assign)
                    and any(getattr(t, "id", "") == "COMPILED" for t in n.targets))
    block = re.search(r"\[tool\.mypy\]\n(.*?)\n\[", (ROOT / "pyproject.toml").read_text(), re.S)
    files = re.findall(r'"([\w/.]+)"', re.search(r"files = \[(.*?)\]", block.group(1), re.S).group(1))
    for mod in compiled:
        assert (ROOT / mod).is_file(), mod
        assert any(mod == f or mod.startswith(f.rstrip("/") + "/") for f in files), mod
