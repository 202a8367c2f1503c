"""Which build this process runs, from the modules it has imported: each SITL child's `--version`.

Why: a child started from a directory that holds another copy of the packages could import that
copy (a source tree: pure Python) while its parent runs the compiled install; the parent's own
answer (`sitl_tools.build`, the installed files) cannot see that. So every process `coax-sitl`
starts answers for itself (`coax-sitl --version` asks each; docs/architecture.md, "Processes").
In simlink because both sides' processes import it and it imports neither side.
"""

from __future__ import annotations

import argparse
import importlib.machinery
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: The project's top-level packages (pyproject's packages.find).
PACKAGES = ("autopilot", "vehicle_sim", "simlink", "gcs_tools", "sitl_tools", "coaxbatch")


@dataclass(frozen=True)
class LoadedBuild:
    """The project's modules this process has imported, the compiled ones, and where from."""

    modules: tuple[str, ...]
    compiled: tuple[str, ...]
    roots: tuple[str, ...]  # the directories the top-level packages were imported from

    @property
    def kind(self) -> str:
        return "compiled" if self.compiled else "pure"

    def describe(self, prog: str) -> str:
        """One line: `PROG: KIND build (C of M imported modules compiled) from ROOT`."""
        return (f"{prog}: {self.kind} build ({len(self.compiled)} of {len(self.modules)} "
                f"imported modules compiled) from {', '.join(self.roots)}")


def loaded_build() -> LoadedBuild:
    """What this process runs now: the project's entries of `sys.modules`, a module compiled
    when its file is an extension (mypyc's `.so`), not by a list that could drift."""
    suffixes = tuple(importlib.machinery.EXTENSION_SUFFIXES)
    modules: list[str] = []
    compiled: list[str] = []
    roots: list[str] = []
    for name, mod in sorted(sys.modules.items()):
        if name.split(".")[0] not in PACKAGES:
            continue
        f = getattr(mod, "__file__", None)
        if not f:
            continue
        modules.append(name)
        if f.endswith(suffixes):
            compiled.append(name)
        if "." not in name:
            root = str(Path(f).parent.parent)
            if root not in roots:
                roots.append(root)
    return LoadedBuild(tuple(modules), tuple(compiled), tuple(roots))


class BuildVersion(argparse.Action):
    """`--version`: print `loaded_build().describe(prog)` and exit 0 (before required options
    are checked, as argparse's own version action)."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kw: Any) -> None:
        kw.setdefault("help", "print which build this process runs (compiled or pure, and from "
                              "where), then exit")
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kw)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        print(loaded_build().describe(parser.prog), flush=True)
        parser.exit(0)
