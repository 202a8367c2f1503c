"""Gain schemas and YAML loading for the controllers.

Each controller declares its gains as a tuple of `GainField` (name, shape, default, range,
description). Defaults live in `autopilot/data/gains_<controller>.yaml`; a user file or dict
overrides any subset, and every value is validated with an error naming the source, the key and
the allowed range. This is the only place in the control core that touches files.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .airframe import ConfigError

DATA_DIR = Path(__file__).resolve().parent.parent / "data"

GainValue = float | bool | tuple[float, float, float]


def vec3(g: Mapping[str, GainValue], key: str) -> tuple[float, float, float]:
    """A validated diagonal gain [x, y, z] of a gain set (typed, so a compiler can unbox it)."""
    v = g[key]
    assert isinstance(v, tuple)
    return v


def scalar(g: Mapping[str, GainValue], key: str) -> float:
    """A validated scalar gain of a gain set, as a float."""
    v = g[key]
    assert not isinstance(v, tuple)
    return float(v)


@dataclass(frozen=True, slots=True)
class GainField:
    """One gain: `size` 3 = a diagonal 3×3 gain given as [x, y, z]; 1 = scalar; 0 = boolean."""

    name: str
    size: int
    lo: float
    hi: float
    description: str
    lo_open: bool = False


def _check_number(v: Any, f: GainField, source: str, label: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(f"{source}: '{label}' must be a number, got {v!r}")
    x = float(v)
    lo_ok = x > f.lo if f.lo_open else x >= f.lo
    if not (math.isfinite(x) and lo_ok and x <= f.hi):
        br = "(" if f.lo_open else "["
        raise ConfigError(f"{source}: '{label}' = {v!r} is outside the allowed range "
                          f"{br}{f.lo:g}, {f.hi:g}]")
    return x


def parse_value(f: GainField, v: Any, source: str) -> GainValue:
    """Validate one value against its field."""
    if f.size == 0:
        if not isinstance(v, bool):
            raise ConfigError(f"{source}: '{f.name}' must be true or false, got {v!r}")
        return v
    if f.size == 1:
        return _check_number(v, f, source, f.name)
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        v = [v, v, v]  # a scalar means the same gain on every axis
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise ConfigError(f"{source}: '{f.name}' must be a list of 3 numbers [x, y, z], got {v!r}")
    a, b, c = (_check_number(x, f, source, f"{f.name}[{i}]") for i, x in enumerate(v))
    return (a, b, c)


def parse_gains(schema: tuple[GainField, ...], data: Mapping[str, Any], source: str,
                base: Mapping[str, GainValue] | None = None) -> dict[str, GainValue]:
    """Validate `data` against `schema`; keys missing from `data` come from `base`.

    Without `base`, every key is required (a defaults file must be complete).
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: gains must be a mapping, got {type(data).__name__}")
    fields = {f.name: f for f in schema}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{source}: unknown gain key(s) {unknown}; allowed: {sorted(fields)}")
    out: dict[str, GainValue] = {}
    for f in schema:
        if f.name in data:
            out[f.name] = parse_value(f, data[f.name], source)
        elif base is not None and f.name in base:
            out[f.name] = base[f.name]
        else:
            raise ConfigError(f"{source}: missing gain key '{f.name}' ({f.description})")
    return out


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping; errors name the file."""
    p = Path(path)
    try:
        with p.open("r", encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read gains file ({exc.strerror})") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: invalid YAML ({exc})") from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: top level must be a mapping")
    return data


#: the packaged defaults as read (path → (mtime, mapping)): a sweep builds a controller per world
#: and per scenario check, and the YAML parse was most of it (≈ 20 ms each)
_PACKAGED: dict[str, tuple[float, dict[str, Any]]] = {}


def _packaged(path: Path) -> dict[str, Any]:
    """`read_yaml` of a packaged defaults file, parsed once per process (a deep copy per call)."""
    key = str(path)
    try:
        mtime = path.stat().st_mtime
    except OSError:
        return read_yaml(path)  # its error names the file
    hit = _PACKAGED.get(key)
    if hit is None or hit[0] != mtime:
        hit = _PACKAGED[key] = (mtime, read_yaml(path))
    return copy.deepcopy(hit[1])


def default_gains_path(controller: str) -> Path:
    return DATA_DIR / f"gains_{controller}.yaml"


def load_gains(controller: str, schema: tuple[GainField, ...],
               override: str | Path | Mapping[str, Any] | None = None) -> dict[str, GainValue]:
    """Defaults from the packaged `gains_<controller>.yaml`, then `override` (a path or a dict)."""
    dpath = default_gains_path(controller)
    defaults = parse_gains(schema, _packaged(dpath), str(dpath))
    if override is None:
        return defaults
    if isinstance(override, (str, Path)):
        return parse_gains(schema, read_yaml(override), str(override), base=defaults)
    return parse_gains(schema, override, "<gains dict>", base=defaults)
