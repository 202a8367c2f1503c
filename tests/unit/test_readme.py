"""The README stays a true front door: its two commands are the ones CI runs, every console
script is named, and it points into docs/ (whose tables tests/unit/test_docs.py checks)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")
CLI_DOC = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")


def _console_scripts() -> list[str]:
    toml = (ROOT / "pyproject.toml").read_text()
    section = toml.split("[project.scripts]", 1)[1].split("\n[", 1)[0]  # tomllib needs 3.11
    return re.findall(r"^([\w-]+)\s*=", section, re.M)


def test_every_console_script_is_documented():
    scripts = _console_scripts()
    assert "coax-sitl" in scripts
    for name in scripts:
        assert f"`{name}" in README, f"console script {name} missing from the README"
        assert f"`{name}" in CLI_DOC, f"console script {name} missing from docs/cli.md"


def test_the_two_commands_are_the_ones_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text()
    assert "pip install . && coax-sitl demo" in README
    assert "pip install '.[test]' && pytest -q" in README
    assert "pip install -q '.[test]' && pytest -q" in ci


def test_readme_is_a_front_door():
    assert len(README.splitlines()) <= 250, "the README is the front door; move detail to docs/"
    for page in ("architecture", "model", "controller", "frames", "mavlink", "safety", "scenarios",
                 "parameters", "cli", "benchmarks"):
        assert f"(docs/{page}.md" in README, f"README does not link docs/{page}.md"
