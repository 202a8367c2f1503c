"""Validation helpers shared by every YAML/dict loader in the project.

Why: a bad configuration must fail at load time with one line that names the file, the key path
(``disturbances[2].amplitude``) and what is allowed, never later as a NaN in the physics.
Usage::

    node = Node.root(load_yaml(path), file=path)
    m = node.get_float("mass", lo=0.0, lo_open=True)
    node.reject_unknown({"mass", "g"})
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import yaml

__all__ = ["ConfigError", "Node", "REQUIRED", "load_yaml", "fmt_range"]


class ConfigError(Exception):
    """A configuration problem; the message is ``<file>: <key>: <what is wrong and allowed>``."""

    def __init__(self, file: str, key: str, problem: str) -> None:
        self.file = file
        self.key = key
        self.problem = problem
        where = f"{file}: {key}" if key else file
        super().__init__(f"{where}: {problem}")


class _Required:
    def __repr__(self) -> str:  # pragma: no cover - cosmetic
        return "REQUIRED"


REQUIRED: Any = _Required()


def fmt_range(lo: float | None, hi: float | None, lo_open: bool = False, hi_open: bool = False) -> str:
    """Interval text such as ``(0, 340]`` for error messages."""
    left = "(" if (lo is None or lo_open) else "["
    right = ")" if (hi is None or hi_open) else "]"
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    return f"{left}{lo_s}, {hi_s}{right}"


def _is_number(v: Any) -> bool:
    # YAML `true` is an int in Python; a bool is never accepted as a number.
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def load_yaml(path: str) -> Mapping[str, Any]:
    """Read a YAML file whose top level must be a mapping; errors name the file."""
    try:
        with open(path, encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
    except OSError as exc:
        raise ConfigError(path, "", f"cannot read file ({exc.strerror})") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(path, "", f"invalid YAML: {exc}".replace("\n", " ")) from exc
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(path, "", f"top level must be a mapping, got {type(data).__name__}")
    return data


@dataclass(frozen=True)
class Node:
    """A mapping inside a configuration, with its file name and key path for error messages."""

    data: Mapping[str, Any]
    file: str = "<config>"
    path: str = ""

    @classmethod
    def root(cls, data: Any, file: str = "<config>") -> Node:
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            raise ConfigError(file, "", f"must be a mapping, got {type(data).__name__}")
        return cls(data, file, "")

    # ---- paths and errors -------------------------------------------------------------------
    def key(self, k: str | int) -> str:
        """Full key path of a child: ``a.b`` or ``a[2]``."""
        if isinstance(k, int):
            return f"{self.path}[{k}]"
        return f"{self.path}.{k}" if self.path else k

    def error(self, k: str | int | None, problem: str) -> ConfigError:
        return ConfigError(self.file, self.path if k is None else self.key(k), problem)

    def __contains__(self, k: str) -> bool:
        return k in self.data

    def raw(self, k: str, default: Any = None) -> Any:
        return self.data.get(k, default)

    def reject_unknown(self, allowed: Iterable[str]) -> None:
        """Unknown keys are errors (a typo must not silently fall back to a default)."""
        allowed_set = set(allowed)
        for k in self.data:
            if k not in allowed_set:
                raise self.error(
                    str(k), f"unknown key; allowed keys here: {', '.join(sorted(allowed_set))}"
                )

    def _fetch(self, k: str, default: Any) -> tuple[bool, Any]:
        if k in self.data and self.data[k] is not None:
            return True, self.data[k]
        if default is REQUIRED:
            raise self.error(k, "missing required key")
        return False, default

    # ---- scalars ------------------------------------------------------------------------------
    def check_float(
        self,
        k: str | int,
        v: Any,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
        hi_open: bool = False,
    ) -> float:
        rng = fmt_range(lo, hi, lo_open, hi_open)
        if not _is_number(v) or not math.isfinite(float(v)):
            raise self.error(k, f"must be a finite number in {rng}, got {v!r}")
        x = float(v)
        if lo is not None and (x < lo or (lo_open and x == lo)):
            raise self.error(k, f"must be in {rng}, got {x:g}")
        if hi is not None and (x > hi or (hi_open and x == hi)):
            raise self.error(k, f"must be in {rng}, got {x:g}")
        return x

    def get_float(
        self,
        k: str,
        default: Any = REQUIRED,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
        hi_open: bool = False,
    ) -> float:
        present, v = self._fetch(k, default)
        if not present:
            return v
        return self.check_float(k, v, lo, hi, lo_open, hi_open)

    def get_int(self, k: str, default: Any = REQUIRED, lo: int | None = None, hi: int | None = None) -> int:
        present, v = self._fetch(k, default)
        if not present:
            return v
        if not isinstance(v, int) or isinstance(v, bool):
            raise self.error(k, f"must be an integer in {fmt_range(lo, hi)}, got {v!r}")
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise self.error(k, f"must be an integer in {fmt_range(lo, hi)}, got {v}")
        return v

    def get_bool(self, k: str, default: Any = REQUIRED) -> bool:
        present, v = self._fetch(k, default)
        if not present:
            return v
        if not isinstance(v, bool):
            raise self.error(k, f"must be true or false, got {v!r}")
        return v

    def get_str(self, k: str, default: Any = REQUIRED, choices: Iterable[str] | None = None) -> str:
        present, v = self._fetch(k, default)
        if not present:
            return v
        ch = None if choices is None else list(choices)
        if not isinstance(v, str):
            allowed = f"one of {', '.join(ch)}" if ch else "a string"
            raise self.error(k, f"must be {allowed}, got {v!r}")
        if ch is not None and v not in ch:
            raise self.error(k, f"must be one of {', '.join(ch)}, got {v!r}")
        return v

    def get_choice_int(self, k: str, default: Any, choices: Iterable[int]) -> int:
        present, v = self._fetch(k, default)
        if not present:
            return v
        ch = list(choices)
        if not _is_number(v) or v not in ch or float(v) != int(v):
            raise self.error(k, f"must be one of {', '.join(str(c) for c in ch)}, got {v!r}")
        return int(v)

    # ---- vectors, sections, lists --------------------------------------------------------------
    def get_vec(
        self,
        k: str,
        n: int = 3,
        default: Any = REQUIRED,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
        hi_open: bool = False,
        scalar_ok: bool = False,
    ) -> tuple[float, ...]:
        """A list of n numbers each in the range (a scalar is broadcast when scalar_ok)."""
        present, v = self._fetch(k, default)
        if not present:
            return v
        rng = fmt_range(lo, hi, lo_open, hi_open)
        if scalar_ok and _is_number(v):
            x = self.check_float(k, v, lo, hi, lo_open, hi_open)
            return (x,) * n
        if not isinstance(v, (list, tuple)) or len(v) != n:
            what = f"a number or a list of {n} numbers" if scalar_ok else f"a list of {n} numbers"
            raise self.error(k, f"must be {what} in {rng}, got {v!r}")
        out = []
        for i, x in enumerate(v):
            sub = Node({}, self.file, self.key(k))
            out.append(sub.check_float(i, x, lo, hi, lo_open, hi_open))
        return tuple(out)

    def get_section(self, k: str, default_empty: bool = True) -> Node:
        present, v = self._fetch(k, {} if default_empty else REQUIRED)
        if not isinstance(v, Mapping):
            raise self.error(k, f"must be a mapping, got {type(v).__name__}")
        return Node(v, self.file, self.key(k))

    def get_list(self, k: str, default_empty: bool = True) -> list[Any]:
        present, v = self._fetch(k, [] if default_empty else REQUIRED)
        if not isinstance(v, (list, tuple)):
            raise self.error(k, f"must be a list, got {type(v).__name__}")
        return list(v)

    def item(self, k: str, i: int, v: Any) -> Node:
        """The mapping at ``k[i]`` as a Node."""
        path = f"{self.key(k)}[{i}]"
        if not isinstance(v, Mapping):
            raise ConfigError(self.file, path, f"must be a mapping, got {type(v).__name__}")
        return Node(v, self.file, path)
