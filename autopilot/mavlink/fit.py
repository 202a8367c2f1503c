"""Saturate a message's fields to what its wire types hold, before it is packed.

Why: pymavlink's ``pack`` raises ``struct.error`` on an int32 field given 2**31 and
``OverflowError`` on a float field given 1e39. A value that got past validation (or one the
vehicle computed: a home 10,000 km up made GLOBAL_POSITION_INT.relative_alt overflow) must
cost at most a clipped field, never the process. ``Fitter.fit`` clamps every integer field to
its type's range (NaN in an integer field becomes 0) and every finite float beyond float32's
range to ±FLT_MAX, and counts what it changed (``stats``, NAMED_VALUE_FLOAT ``MAV_SAT``). Double
fields and ±inf / NaN floats are packed as they are (IEEE holds them).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

log = logging.getLogger(__name__)

FLT_MAX = 3.4028234663852886e38
INT_RANGES: dict[str, tuple[int, int]] = {
    "int8_t": (-(2**7), 2**7 - 1), "uint8_t": (0, 2**8 - 1), "uint8_t_mavlink_version": (0, 255),
    "int16_t": (-(2**15), 2**15 - 1), "uint16_t": (0, 2**16 - 1),
    "int32_t": (-(2**31), 2**31 - 1), "uint32_t": (0, 2**32 - 1),
    "int64_t": (-(2**63), 2**63 - 1), "uint64_t": (0, 2**64 - 1),
}

#: per message class: (field, lo, hi, is_float, is_array) of the fields that can overflow
_Plan = tuple[tuple[str, int, int, bool, bool], ...]
_PLANS: dict[type, _Plan] = {}


def _plan(cls: type) -> _Plan:
    out = []
    ordered = list(cls.ordered_fieldnames)  # type: ignore[attr-defined]
    for name, ftype in zip(cls.fieldnames, cls.fieldtypes, strict=True):  # type: ignore[attr-defined]
        is_array = bool(cls.array_lengths[ordered.index(name)])  # type: ignore[attr-defined]
        if ftype == "float":
            out.append((name, 0, 0, True, is_array))
        elif ftype in INT_RANGES:
            lo, hi = INT_RANGES[ftype]
            out.append((name, lo, hi, False, is_array))
    plan = tuple(out)
    _PLANS[cls] = plan
    return plan


def _clamp(v, lo: int, hi: int, is_float: bool):
    """`v` fitted to the field (the same object when it already fits)."""
    if is_float:
        if isinstance(v, (int, float)) and math.isfinite(v) and abs(v) > FLT_MAX:
            return math.copysign(FLT_MAX, v)
        return v
    if isinstance(v, int):
        return v if lo <= v <= hi else (lo if v < lo else hi)
    if isinstance(v, float):  # a float handed to an integer field
        if math.isnan(v):
            return 0
        return int(max(lo, min(hi, v))) if math.isfinite(v) else (lo if v < 0 else hi)
    return v


@dataclass(slots=True)
class FitStats:
    fields: int = 0  # fields clamped, in all
    by_message: dict[str, int] = field(default_factory=dict)  # message name → fields clamped


class Fitter:
    """Clamps messages before they are sent; counts per message (see module doc)."""

    def __init__(self) -> None:
        self.stats = FitStats()

    def fit(self, msg) -> int:
        """Clamp `msg`'s fields in place; return how many were changed."""
        plan = _PLANS.get(type(msg))
        if plan is None:
            plan = _plan(type(msg))
        n = 0
        for name, lo, hi, is_float, is_array in plan:
            v = getattr(msg, name)
            # the common case first, without a call: a float or an int that already fits
            # (NaN fails both comparisons and takes the full path, which keeps it). Every
            # streamed message passes here, 350 a second at real time (docs/benchmarks.md)
            if is_float:
                if type(v) is float and -FLT_MAX <= v <= FLT_MAX:
                    continue
            elif type(v) is int and lo <= v <= hi:
                continue
            if is_array and isinstance(v, (list, tuple)):
                new = [_clamp(c, lo, hi, is_float) for c in v]
                changed = sum(1 for a, b in zip(new, v, strict=True) if a is not b)
                if changed:
                    setattr(msg, name, new)
                    n += changed
                continue
            c = _clamp(v, lo, hi, is_float)
            if c is not v:
                setattr(msg, name, c)
                n += 1
        if n:
            name = msg.get_type()
            first = name not in self.stats.by_message
            self.stats.fields += n
            self.stats.by_message[name] = self.stats.by_message.get(name, 0) + n
            if first:  # once per message type: a stuck value would otherwise log every period
                log.warning("%s: %d field(s) out of their wire range, saturated", name, n)
        return n
