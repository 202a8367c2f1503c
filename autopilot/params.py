"""The one typed parameter registry of coaxpilot (docs/parameters.md).

Every tunable of the autopilot (commander, guidance, controller gains, ...) is a `Param` defined
here at start-up with a name of at most 16 characters (the MAVLink PARAM_VALUE `param_id` limit),
a type, a default, a range, a unit and a description. The same names appear in the YAML/JSON
parameter file, on the MAVLink parameter protocol (0-based `param_index` = definition order, so
ground stations can re-request missing indices) and in the README table (`to_markdown`).

Why one registry: a range check in one place means a value refused over MAVLink is also refused
from a file, and change callbacks let the controller pick up new gains live.
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from enum import Enum
from pathlib import Path
from typing import Any

import yaml

from autopilot.atomicfile import write_text_atomic

log = logging.getLogger(__name__)

NAME_MAX = 16  # MAVLink param_id is char[16]
_NAME_RE = re.compile(r"^[A-Z][A-Z0-9_]*$")

Value = float | int | bool
ChangeCallback = Callable[[str, Value, Value], None]  # (name, old, new)


class ParamError(ValueError):
    """A parameter definition, value or file was refused; the message says which and why."""


class ParamType(str, Enum):
    FLOAT = "float"
    INT = "int"
    BOOL = "bool"
    ENUM = "enum"  # an int whose allowed values are named (`choices`)


_TYPE_ALIASES: dict[Any, ParamType] = {
    float: ParamType.FLOAT,
    int: ParamType.INT,
    bool: ParamType.BOOL,
    "float": ParamType.FLOAT,
    "int": ParamType.INT,
    "bool": ParamType.BOOL,
    "enum": ParamType.ENUM,
}


@dataclass(frozen=True)
class Param:
    """One parameter's definition (its current value lives in the registry)."""

    name: str
    type: ParamType
    default: Value
    min: float | None = None
    max: float | None = None
    unit: str = ""
    description: str = ""
    choices: Mapping[int, str] = field(default_factory=dict)  # ENUM only: value → label
    reboot_required: bool = False  # a change applies only after a restart (component metadata)

    def range_text(self) -> str:
        """Human-readable allowed values, used in every refusal message."""
        if self.type is ParamType.BOOL:
            return "0 or 1"
        if self.type is ParamType.ENUM:
            return ", ".join(f"{k} ({v})" for k, v in self.choices.items())
        lo = "-inf" if self.min is None else _fmt(self.min)
        hi = "+inf" if self.max is None else _fmt(self.max)
        return f"[{lo}, {hi}]"

    def coerce(self, value: Any) -> Value:
        """Return `value` as this parameter's type, or raise ParamError naming the range."""
        if isinstance(value, str):
            value = self._parse_str(value)
        if isinstance(value, bool):
            num = float(value)
        elif isinstance(value, int | float):
            num = float(value)
        else:
            raise ParamError(f"{self.name}: value {value!r} is not a number; allowed {self.range_text()}")
        if not math.isfinite(num):
            raise ParamError(f"{self.name}: value {value!r} is not finite; allowed {self.range_text()}")
        if self.type is ParamType.FLOAT:
            out: Value = num
        else:
            if num != round(num):
                raise ParamError(
                    f"{self.name}: value {value!r} is not an integer; allowed {self.range_text()}"
                )
            out = int(round(num))
            if self.type is ParamType.BOOL:
                if out not in (0, 1):
                    raise ParamError(f"{self.name}: value {value!r} out of range; allowed 0 or 1")
                return bool(out)
            if self.type is ParamType.ENUM:
                if out not in self.choices:
                    raise ParamError(
                        f"{self.name}: value {value!r} not allowed; allowed {self.range_text()}"
                    )
                return out
        if (self.min is not None and num < self.min) or (self.max is not None and num > self.max):
            raise ParamError(
                f"{self.name}: value {_fmt(num)} out of range {self.range_text()}"
                + (f" {self.unit}" if self.unit else "")
            )
        return out

    def _parse_str(self, text: str) -> Value:
        s = text.strip()
        if self.type is ParamType.ENUM:
            for k, label in self.choices.items():
                if label.lower() == s.lower():
                    return k
        if self.type is ParamType.BOOL and s.lower() in ("true", "false", "yes", "no", "on", "off"):
            return s.lower() in ("true", "yes", "on")
        try:
            return float(s)
        except ValueError:
            raise ParamError(
                f"{self.name}: value {text!r} is not a number; allowed {self.range_text()}"
            ) from None


def _fmt(x: float) -> str:
    return f"{x:g}"


def param(
    name: str,
    type: Any,
    default: Value,
    min: float | None = None,
    max: float | None = None,
    unit: str = "",
    description: str = "",
    choices: Mapping[int, str] | None = None,
    reboot_required: bool = False,
) -> Param:
    """Build and check a Param definition (a table of these can be passed to `define_all`)."""
    if not isinstance(name, str) or not (1 <= len(name) <= NAME_MAX) or not _NAME_RE.match(name):
        raise ParamError(
            f"parameter name {name!r}: must be 1..{NAME_MAX} characters of A-Z, 0-9, _ "
            "starting with a letter"
        )
    try:
        ptype = type if isinstance(type, ParamType) else _TYPE_ALIASES[type]
    except (KeyError, TypeError):
        raise ParamError(f"{name}: type {type!r} not one of float, int, bool, enum") from None
    ch = dict(choices or {})
    if ptype is ParamType.ENUM and not ch:
        raise ParamError(f"{name}: an enum parameter needs choices")
    if ptype is not ParamType.ENUM and ch:
        raise ParamError(f"{name}: choices are only for enum parameters")
    if min is not None and max is not None and min > max:
        raise ParamError(f"{name}: min {min} > max {max}")
    p = Param(name, ptype, default, min, max, unit, description, ch, reboot_required)
    # The default must itself be valid: a definition bug, caught at start-up.
    object.__setattr__(p, "default", p.coerce(default))
    return p


def param_mapping(data: Any) -> dict | None:
    """The name → value mapping of a parsed parameter file: the mapping itself, or under a
    ``params:`` key (our saved files); an empty file is an empty mapping; None if neither."""
    if data is None:
        return {}
    if isinstance(data, dict) and isinstance(data.get("params"), dict):
        data = data["params"]
    return data if isinstance(data, dict) else None


class ParamRegistry:
    """Typed parameters with range checks, stable index order, change callbacks and persistence."""

    def __init__(self) -> None:
        self._defs: dict[str, Param] = {}
        self._values: dict[str, Value] = {}
        self._order: list[str] = []
        self._callbacks: dict[str | None, list[ChangeCallback]] = {}

    # ---- definition -------------------------------------------------------------------------
    def define(
        self,
        name: str,
        type: Any,
        default: Value,
        min: float | None = None,
        max: float | None = None,
        unit: str = "",
        description: str = "",
        choices: Mapping[int, str] | None = None,
    ) -> Param:
        """Define one parameter (its value starts at `default`); see `param` for the checks."""
        return self.add(param(name, type, default, min, max, unit, description, choices))

    def add(self, p: Param) -> Param:
        """Add a ready Param. Re-adding an identical definition is a no-op; a different one fails."""
        old = self._defs.get(p.name)
        if old is not None:
            if old == p:
                return old
            raise ParamError(f"{p.name}: already defined differently ({old} vs {p})")
        self._defs[p.name] = p
        self._values[p.name] = p.default
        self._order.append(p.name)
        return p

    def define_all(self, params: Iterable[Param]) -> None:
        for p in params:
            self.add(p)

    # ---- access -----------------------------------------------------------------------------
    def __contains__(self, name: object) -> bool:
        return name in self._defs

    def __len__(self) -> int:
        return len(self._order)

    def __iter__(self) -> Iterator[Param]:
        return (self._defs[n] for n in self._order)

    def names(self) -> list[str]:
        return list(self._order)

    def spec(self, name: str) -> Param:
        try:
            return self._defs[name]
        except KeyError:
            raise ParamError(f"unknown parameter {name!r}") from None

    def get(self, name: str) -> Value:
        try:
            return self._values[name]
        except KeyError:
            raise ParamError(f"unknown parameter {name!r}") from None

    def __getitem__(self, name: str) -> Value:
        return self.get(name)

    def get_float(self, name: str) -> float:
        """The value as float (what MAV_PARAM_TYPE_REAL32 carries)."""
        return float(self.get(name))

    def index_of(self, name: str) -> int:
        """0-based `param_index` for PARAM_VALUE: definition order, stable within a run."""
        self.spec(name)
        return self._order.index(name)

    def by_index(self, index: int) -> Param:
        if not 0 <= index < len(self._order):
            raise ParamError(f"parameter index {index} out of range [0, {len(self._order) - 1}]")
        return self._defs[self._order[index]]

    def values(self) -> dict[str, Value]:
        return {n: self._values[n] for n in self._order}

    # ---- change -----------------------------------------------------------------------------
    def set(self, name: str, value: Any) -> Value:
        """Set a value after the type/range check; on refusal the old value is kept.

        Returns the stored value. Callbacks run only when the value actually changes.
        """
        p = self.spec(name)
        new = p.coerce(value)
        old = self._values[name]
        if new == old and type(new) is type(old):
            return old
        self._values[name] = new
        self._notify(name, old, new)
        return new

    def set_default(self, name: str, value: Any) -> Value:
        """Replace `name`'s default (PX4's `param set-default` in an airframe file): the value
        follows when it was at the old default. Stores save what differs from the default, so
        an airframe's default is not written into a user's parameter file."""
        p = self.spec(name)
        new = p.coerce(value)
        self._defs[name] = replace(p, default=new)
        if self._values[name] == p.default:
            self.set(name, new)
        return new

    def reset(self, name: str) -> Value:
        return self.set(name, self.spec(name).default)

    def reset_all(self) -> None:
        for n in self._order:
            self.reset(n)

    def on_change(self, name: str | None, callback: ChangeCallback) -> Callable[[], None]:
        """Call `callback(name, old, new)` after `name` changes (None: after any change).

        Returns a function that removes the callback.
        """
        if name is not None:
            self.spec(name)
        self._callbacks.setdefault(name, []).append(callback)

        def remove() -> None:
            lst = self._callbacks.get(name, [])
            if callback in lst:
                lst.remove(callback)

        return remove

    def _notify(self, name: str, old: Value, new: Value) -> None:
        for cb in (*self._callbacks.get(name, ()), *self._callbacks.get(None, ())):
            try:
                cb(name, old, new)
            except Exception:  # a broken listener must not undo an accepted change
                log.exception("parameter callback for %s failed", name)

    # ---- persistence ------------------------------------------------------------------------
    def load(self, path: str | os.PathLike[str], strict: bool = True) -> list[str]:
        """Apply values from a YAML or JSON mapping `{NAME: value}` (or `{params: {...}}`).

        strict=True: any unknown name or bad value raises ParamError naming the file and key, and
        nothing is applied (all-or-nothing). strict=False: bad entries are skipped with a warning
        (for a saved file from an older version). Returns the list of problems found.
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as e:
            raise ParamError(f"{path}: cannot read parameter file: {e}") from e
        try:
            data = json.loads(text) if path.suffix.lower() == ".json" else yaml.safe_load(text)
        except (json.JSONDecodeError, yaml.YAMLError) as e:
            raise ParamError(f"{path}: not valid {path.suffix or 'YAML'}: {e}") from e
        data = param_mapping(data)
        if data is None:
            raise ParamError(f"{path}: expected a mapping of parameter names to values")
        staged: dict[str, Value] = {}
        problems: list[str] = []
        for key, raw in data.items():
            if key not in self._defs:
                problems.append(f"{path}: key {key!r}: unknown parameter")
                continue
            try:
                staged[key] = self._defs[key].coerce(raw)
            except ParamError as e:
                problems.append(f"{path}: key {key!r}: {e}")
        if problems and strict:
            raise ParamError("; ".join(problems))
        for msg in problems:
            log.warning("%s (skipped)", msg)
        for key, val in staged.items():
            self.set(key, val)
        return problems

    def changed_values(self) -> dict[str, Value]:
        """The values that differ from their defaults (what a parameter file needs to keep)."""
        return {k: v for k, v in self._values.items() if v != self._defs[k].default}

    def save(self, path: str | os.PathLike[str], only_changed: bool = False) -> None:
        """Write the values atomically (temp file in the same directory, fsync, rename).

        A crash at any moment leaves either the old file or the new one, never a torn file.
        JSON for a .json suffix, YAML otherwise. `only_changed` writes just the values that
        differ from their defaults (as PX4 does), so defaults given at start-up (e.g. the
        autopilot's `--controller`) still apply to every parameter nobody set.
        """
        path = Path(path)
        vals = self.changed_values() if only_changed else self.values()
        if path.suffix.lower() == ".json":
            text = json.dumps(vals, indent=1) + "\n"
        else:
            text = "# coaxpilot parameters\n" + yaml.safe_dump(vals, sort_keys=False)
        write_text_atomic(path, text)

    def to_markdown(self, prefix: str | None = None) -> str:
        """The registry as a Markdown table (for the README); `prefix` filters by group."""
        rows = [
            "| Name | Type | Default | Min | Max | Unit | Description |",
            "|---|---|---|---|---|---|---|",
        ]
        for p in self:
            if prefix is not None and not p.name.startswith(prefix):
                continue
            if p.type is ParamType.ENUM:
                lo, hi = "", ""
                desc = f"{p.description} ({p.range_text()})"
            else:
                lo = "" if p.min is None else _fmt(p.min)
                hi = "" if p.max is None else _fmt(p.max)
                desc = p.description
            default = int(p.default) if p.type is ParamType.BOOL else p.default
            desc = desc.replace("|", "\\|")
            rows.append(
                f"| `{p.name}` | {p.type.value} | {default:g} | {lo} | {hi} | {p.unit} | {desc} |"
            )
        return "\n".join(rows) + "\n"
