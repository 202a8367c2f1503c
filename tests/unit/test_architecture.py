"""Dependencies point one way and packages stay small: checked on every module's imports (AST,
including imports inside functions).

    autopilot ─┐            ┌─ vehicle_sim
               └→ simlink ←─┘        (the link contract; imports neither)
                     ↑
    gcs_tools (ground station: the contract only, no onboard or simulator code) ← sitl_tools
    coaxbatch (N worlds as arrays) → autopilot.control, vehicle_sim (imported by neither;
        sitl_tools's batched sweep imports it)
"""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("autopilot", "vehicle_sim", "simlink", "gcs_tools", "sitl_tools", "coaxbatch")
MAX_LINES = 600


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(f): f for pkg in PACKAGES for f in sorted((ROOT / pkg).rglob("*.py"))}


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Every module `name` imports (absolute names; relative imports resolved)."""
    is_pkg = path.name == "__init__.py"
    here = name.split(".") if is_pkg else name.split(".")[:-1]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = here[: len(here) - node.level + 1] if node.level else []
            mod = ".".join([*base, *(node.module.split(".") if node.module else [])])
            out.add(mod)
            for a in node.names:  # `from pkg import module`
                if f"{mod}.{a.name}" in MODULES:
                    out.add(f"{mod}.{a.name}")
    return out


IMPORTS = {name: _imports(name, path) for name, path in MODULES.items()}


def _top(mod: str) -> str:
    return mod.split(".")[0]


def _offenders(package: str, forbidden: tuple[str, ...]) -> list[str]:
    return sorted(f"{m} imports {i}" for m, imps in IMPORTS.items() if _top(m) == package
                  for i in imps if _top(i) in forbidden)


def test_autopilot_never_imports_vehicle_sim():
    assert _offenders("autopilot", ("vehicle_sim",)) == []


def test_vehicle_sim_never_imports_autopilot():
    assert _offenders("vehicle_sim", ("autopilot",)) == []


def test_simlink_imports_none_of_the_sides_nor_the_tools():
    """The contract (simulator link and ground station alike) imports none of its users."""
    assert _offenders("simlink", ("autopilot", "vehicle_sim", "gcs_tools", "sitl_tools")) == []


def test_the_batched_core_imports_only_the_control_core_of_the_autopilot_and_none_imports_it():
    """coaxbatch batches the plant and the controllers, so it may read both sides; the
    onboard and simulator packages (and the link contract) never depend on it."""
    for pkg in ("autopilot", "vehicle_sim", "simlink"):
        assert _offenders(pkg, ("coaxbatch",)) == []
    wide = sorted(f"{m} imports {i}" for m, imps in IMPORTS.items() if _top(m) == "coaxbatch"
                  for i in imps if _top(i) == "autopilot" and not i.startswith("autopilot.control"))
    assert wide == []


def test_the_ground_station_never_imports_the_sitl_tooling():
    assert _offenders("gcs_tools", ("sitl_tools",)) == []


#: gcs_tools modules that still build on the onboard C² path math (`autopilot.guidance`'s
#: profiles and line planner, `autopilot.control.types.Reference`): the scenario references,
#: which the scenario pilot samples onboard every tick (compiled) and ``coax-gcs traj`` plays as
#: Offboard streams. Loaded only by the ``traj`` command (not by ``import gcs_tools.cli``,
#: checked below); the list may only shrink.
ONBOARD_MATH_USERS = ("gcs_tools.references",)


def test_the_ground_station_imports_no_onboard_nor_simulator_code():
    """A ground station works against any autopilot: mode ids, geodesy, the signing-key format
    and the injection encoding come from the contract (`simlink`), never from `autopilot` or
    `vehicle_sim` (imports inside functions count)."""
    found = [o for o in _offenders("gcs_tools", ("autopilot", "vehicle_sim"))
             if o.split(" ")[0] not in ONBOARD_MATH_USERS]
    assert found == []
    users = {o.split(" ")[0] for o in _offenders("gcs_tools", ("autopilot",))}
    assert users <= set(ONBOARD_MATH_USERS)


def test_the_ground_station_cli_loads_no_onboard_module():
    """What `python -X importtime -c "import gcs_tools.cli"` shows, checked in a fresh
    interpreter: not one `autopilot` or `vehicle_sim` module is loaded."""
    code = ("import sys, gcs_tools.cli, gcs_tools.client; print(sorted(m for m in sys.modules "
            "if m.split('.')[0] in ('autopilot', 'vehicle_sim')))")
    cp = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                        timeout=60)
    assert cp.returncode == 0, cp.stderr
    assert cp.stdout.strip() == "[]"


def test_no_private_name_in_any_all():
    """`__all__` is a module's public interface: no `_private` name in it (gcs_tools.cli once
    exported ten)."""
    bad = []
    for m, path in MODULES.items():
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "__all__"
                                                    for t in node.targets):
                try:
                    names = ast.literal_eval(node.value)
                except ValueError:  # computed (autopilot.commander's): ask the module
                    names = importlib.import_module(m).__all__
                bad += [f"{m}: {n}" for n in names if n.startswith("_")]
    assert bad == []


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as [a, b, ..., a], or None (iterative DFS)."""
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    for start in sorted(graph):
        if state.get(start):
            continue
        stack = [(start, iter(sorted(graph[start])))]
        path = [start]
        state[start] = 1
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                stack.pop()
                path.pop()
                state[node] = 2
            elif state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            elif not state.get(nxt):
                state[nxt] = 1
                path.append(nxt)
                stack.append((nxt, iter(sorted(graph[nxt]))))
    return None


def test_no_import_cycle_between_modules():
    """A module importing its own package's __init__ is not a cycle (Python runs __init__
    first); every other edge between our modules counts."""
    graph = {m: {i for i in imps if i in MODULES and i != m and not m.startswith(i + ".")}
             for m, imps in IMPORTS.items()}
    cycle = _find_cycle(graph)
    assert cycle is None, "import cycle: " + " → ".join(cycle or [])


def test_no_module_above_600_lines_in_any_package():
    big = sorted(f"{m}: {n} lines" for m, p in MODULES.items()
                 if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES)
    assert big == []
