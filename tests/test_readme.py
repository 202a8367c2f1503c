"""The README stays true: its parameter table is the registry's, its commands exist."""

from __future__ import annotations

import re
from pathlib import Path

from autopilot.app import build_autopilot

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")
REGEN = ("python -c 'from autopilot.app import build_autopilot; "
         "print(build_autopilot().registry.to_markdown(), end=\"\")'")


def test_parameter_table_is_the_registry():
    m = re.search(r"<!-- params:begin -->\n(.*?)<!-- params:end -->", README, re.S)
    assert m, "README has no <!-- params:begin --> ... <!-- params:end --> block"
    expected = build_autopilot().registry.to_markdown()
    assert m.group(1) == expected, f"README parameter table is stale; regenerate with: {REGEN}"


def test_every_console_script_is_documented():
    toml = (ROOT / "pyproject.toml").read_text()
    section = toml.split("[project.scripts]", 1)[1].split("\n[", 1)[0]  # tomllib needs 3.11
    scripts = re.findall(r"^([\w-]+)\s*=", section, re.M)
    assert "coax-sitl" in scripts
    for name in scripts:
        assert f"`{name}" in README, f"console script {name} missing from the README"


def test_the_two_commands_are_the_ones_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text()
    assert "pip install . && coax-sitl demo" in README
    assert "pip install '.[test]' && python -m pytest -q" in README
    assert "pip install -q '.[test]' && python -m pytest -q" in ci
