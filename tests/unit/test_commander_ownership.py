"""The commander by ownership (issue 30): every field of a commander part is written only by the
class that declares it, no part is a subclass chain over shared state, no class is over 400
lines, and the mode and failsafe-row unit tests build no `Commander`.

Why a test: the commander used to be seven subclasses sharing 70 fields, 17 of them written by
two or more parts; an AST check keeps it from growing back (docs/architecture.md "The
commander").
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "autopilot" / "commander"
# bases meant to be extended: each mode object owns the fields `Mode.__init__` declares for it
EXTENSION_BASES = {"Mode"}
MAX_CLASS_LINES = 400


def _classes() -> dict[str, tuple[Path, ast.ClassDef]]:
    out: dict[str, tuple[Path, ast.ClassDef]] = {}
    for path in sorted(PKG.glob("*.py")):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.ClassDef):
                assert node.name not in out, f"class {node.name} defined twice in the commander"
                out[node.name] = (path, node)
    return out


def _assigned(fn: ast.AST):
    """(attribute target, line) of every assignment (=, annotated, augmented) in a function,
    tuples and lists unpacked."""
    for n in ast.walk(fn):
        targets: list[ast.expr] = []
        if isinstance(n, ast.Assign):
            targets = list(n.targets)
        elif isinstance(n, (ast.AnnAssign, ast.AugAssign)):
            targets = [n.target]
        while targets:
            t = targets.pop()
            if isinstance(t, (ast.Tuple, ast.List)):
                targets.extend(t.elts)
            elif isinstance(t, ast.Attribute):
                yield t, n.lineno


def _is_self(e: ast.expr) -> bool:
    return isinstance(e, ast.Name) and e.id == "self"


def _self_writes(fn: ast.AST) -> list[tuple[str, int]]:
    """(field, line) of every `self.x = / self.x: T = / self.x += ...` in a function."""
    return [(t.attr, line) for t, line in _assigned(fn) if _is_self(t.value)]


def _foreign_writes(fn: ast.AST) -> list[tuple[str, str, int]]:
    """(object, field, line) of every `a.b = ...` / `self.a.b = ...` whose object is not self."""
    return [(ast.unparse(t.value), t.attr, line) for t, line in _assigned(fn) if not _is_self(t.value)]


def _init_fields(cls: ast.ClassDef) -> set[str]:
    for b in cls.body:
        if isinstance(b, ast.FunctionDef) and b.name == "__init__":
            return {f for f, _ in _self_writes(b)}
    return set()


def _is_record(cls: ast.ClassDef) -> bool:
    """A dataclass: a plain record its holder fills in (MissionPlan, OrbitState, FailsafeState)."""
    return any("dataclass" in ast.unparse(d) for d in cls.decorator_list)


def test_no_subclass_chain_over_shared_state():
    """A class's base is `object`, an enum/protocol, or an extension base (Mode, ArmingCheck)."""
    classes = _classes()
    for name, (path, cls) in classes.items():
        for b in cls.bases:
            base = ast.unparse(b)
            if base in classes:
                assert base in EXTENSION_BASES | {"ArmingCheck"}, f"{path.name}: {name}({base}): a chain"


def test_every_field_is_written_only_by_its_owner():
    classes = _classes()
    errors = []
    for name, (path, cls) in classes.items():
        if _is_record(cls):
            continue
        own = _init_fields(cls)
        inherited = set().union(*(_init_fields(classes[ast.unparse(b)][1]) for b in cls.bases
                                  if ast.unparse(b) in EXTENSION_BASES))
        for b in cls.body:
            if not isinstance(b, ast.FunctionDef):
                continue
            for f, line in _self_writes(b):
                if f not in own and f not in inherited:
                    errors.append(f"{path.name}:{line} {name}.{b.name} writes self.{f}, not declared in "
                                  f"{name}.__init__")
    assert not errors, "\n".join(errors)


def _record_fields(cls: ast.ClassDef) -> set[str]:
    return {b.target.id for b in cls.body if isinstance(b, ast.AnnAssign) and isinstance(b.target, ast.Name)}


def test_no_part_writes_another_parts_field():
    """`x.f = ...` on another object is allowed only for a record's field (dataclasses are
    records, filled in by their holder: MissionPlan, OrbitState, FailsafeState); a field of a
    commander part is written by its own methods only."""
    classes = _classes()
    records = set().union(*(_record_fields(c) for _, c in classes.values() if _is_record(c)))
    owned: dict[str, set[str]] = {}
    for name, (_, cls) in classes.items():
        if not _is_record(cls):
            for f in _init_fields(cls) - records:
                owned.setdefault(f, set()).add(name)
    errors = []
    for name, (path, cls) in classes.items():
        for b in cls.body:
            if isinstance(b, ast.FunctionDef):
                for obj, f, line in _foreign_writes(b):
                    if f in owned:
                        errors.append(f"{path.name}:{line} {name}.{b.name} writes {obj}.{f} "
                                      f"(owned by {sorted(owned[f])})")
    assert not errors, "\n".join(errors)


def test_no_commander_class_over_400_lines():
    for name, (path, cls) in _classes().items():
        n = (cls.end_lineno or cls.lineno) - cls.lineno + 1
        assert n <= MAX_CLASS_LINES, f"{path.name}: class {name} is {n} lines > {MAX_CLASS_LINES}"


def test_no_stub_left():
    """No "implemented by a later part" method: nothing in the commander raises NotImplementedError."""
    for path in PKG.glob("*.py"):
        assert "NotImplementedError" not in path.read_text(), path.name


def test_mode_and_failsafe_row_tests_build_no_commander():
    files = sorted((ROOT / "tests" / "unit").glob("test_modes_*.py")) + [
        ROOT / "tests" / "unit" / "test_failsafe_supervisor.py"]
    assert len(files) >= 2
    for f in files:
        tree = ast.parse(f.read_text())
        for n in ast.walk(tree):
            if isinstance(n, ast.Name):
                assert n.id not in ("Commander", "CommanderCore"), f"{f.name}:{n.lineno} uses {n.id}"
            if isinstance(n, ast.ImportFrom) and n.module:
                assert n.module not in ("autopilot.commander.commander", "autopilot.commander.core"), f.name
