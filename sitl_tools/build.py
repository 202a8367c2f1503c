"""Which build is running: the typed hot path compiled by mypyc, or the same source as Python.

Why: the two builds fly the same flights (tests/unit/test_compiled_build.py) at different speeds,
so a figure is only meaningful with the build beside it (`coax-sitl --version`, the benchmarks).
Found by looking at the installed files, not by a list that could drift from setup.py.
"""

from __future__ import annotations

import importlib.machinery
import importlib.metadata
from dataclasses import dataclass
from pathlib import Path

import autopilot
import gcs_tools
import simlink
import sitl_tools
import vehicle_sim

PACKAGES = (autopilot, vehicle_sim, simlink, gcs_tools, sitl_tools)


@dataclass(frozen=True)
class BuildInfo:
    version: str
    compiled: tuple[str, ...]  # dotted names of the modules running as compiled extensions

    @property
    def kind(self) -> str:
        return "compiled" if self.compiled else "pure"

    def describe(self) -> str:
        if self.compiled:
            return (f"coaxpilot {self.version}, compiled build: {len(self.compiled)} hot modules "
                    f"built by mypyc ({', '.join(self.compiled)})")
        return (f"coaxpilot {self.version}, pure-Python build (no compiled module: an editable "
                f"install, COAXPILOT_PURE=1, or no C compiler at install time)")


def build_info() -> BuildInfo:
    suffixes = tuple(importlib.machinery.EXTENSION_SUFFIXES)
    found: list[str] = []
    for pkg in PACKAGES:
        root = Path(pkg.__file__).parent
        for f in sorted(root.rglob("*")):
            if f.name.endswith(suffixes):
                rel = f.relative_to(root.parent).as_posix()
                found.append(rel[: -len(next(s for s in suffixes if rel.endswith(s)))]
                             .replace("/", "."))
    try:
        version = importlib.metadata.version("coaxpilot")
    except importlib.metadata.PackageNotFoundError:
        version = "(not installed)"
    return BuildInfo(version, tuple(found))
