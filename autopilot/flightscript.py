"""Timed flight scripts: drive the commander's internal command interface without a ground station.

Why: until (and besides) the MAVLink services, tests and headless runs fly the autopilot with the
same calls a ground station's commands end up in (arm, takeoff, goto_local, land, ...).

Syntax (``--script``): commands separated by ``;`` or newlines, each ``t=SECONDS VERB ARGS``,
times in simulated seconds after the autopilot's first measurement::

    t=3 arm; t=3.5 takeoff 2; t=11 goto 1 1 2; t=18 land; t=28 quit

(on the default EKF the vehicle can arm once its estimator has aligned, ≈ 1.5 s after start:
an ``arm`` at t=0 is refused)

(``#`` starts a comment to the end of the line) or a YAML file (``--script flight.yaml``) with a list of ``{t: 0.5, cmd: takeoff, args: [2]}``.

Verbs: ``arm [force]``, ``disarm [force]``, ``takeoff [ALT_REL]``, ``goto NORTH EAST ALT_REL
[YAW_DEG]`` (local, metres from home, yaw in degrees clockwise from north as on MAVLink),
``land``, ``rtl``, ``hold``, ``quit`` (the autopilot exits cleanly, closing its logs).
A refused command is logged with the commander's reason and recorded in `results`; it is not
retried, and the autopilot's exit status after the script's ``quit`` is `EXIT_REFUSED` (a script
that could not do what it says does not end as a success).
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass, field
from typing import Any

import yaml

log = logging.getLogger(__name__)
EXIT_REFUSED = 3  # coax-autopilot's exit status when a script command was refused

# verb → (min args, max args)
VERBS: dict[str, tuple[int, int]] = {
    "arm": (0, 1), "disarm": (0, 1), "takeoff": (0, 1), "goto": (3, 4),
    "land": (0, 0), "rtl": (0, 0), "hold": (0, 0), "quit": (0, 0),
}


class ScriptError(ValueError):
    """A flight script that cannot be parsed; names the source, the entry and what is allowed."""


@dataclass(frozen=True, slots=True)
class ScriptCommand:
    t: float  # [s] after the first measurement
    verb: str
    args: tuple[Any, ...] = ()

    def __str__(self) -> str:
        return f"t={self.t:g} {' '.join([self.verb, *map(str, self.args)])}"


@dataclass(slots=True)
class ScriptResult:
    t: float  # simulated time it ran [s, relative]
    command: ScriptCommand
    accepted: bool
    reason: str


def _check(src: str, i: int, t: Any, verb: Any, args: list[Any]) -> ScriptCommand:
    where = f"{src}: command {i + 1}"
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or t < 0:
        raise ScriptError(f"{where}: t must be a number ≥ 0, got {t!r}")
    if verb not in VERBS:
        raise ScriptError(f"{where}: unknown command {verb!r}; allowed: {', '.join(VERBS)}")
    lo, hi = VERBS[verb]
    if not lo <= len(args) <= hi:
        raise ScriptError(f"{where}: {verb} takes {lo}..{hi} arguments, got {len(args)}")
    out: list[Any] = []
    for a in args:
        if verb in ("arm", "disarm"):
            if a != "force":
                raise ScriptError(f"{where}: {verb} accepts only 'force', got {a!r}")
            out.append(a)
            continue
        try:
            v = float(a)
        except (TypeError, ValueError):
            raise ScriptError(f"{where}: {verb} argument {a!r} is not a number") from None
        if not math.isfinite(v):
            raise ScriptError(f"{where}: {verb} argument {a!r} must be finite")
        out.append(v)
    return ScriptCommand(float(t), verb, tuple(out))


def parse_script(text: str, src: str = "--script") -> list[ScriptCommand]:
    """Parse the inline form; sorted by time (stable for equal times)."""
    cmds: list[ScriptCommand] = []
    # a '#' comments out the rest of its line
    entries = [e.strip() for line in text.splitlines() for e in line.split("#")[0].split(";")]
    for i, e in enumerate(x for x in entries if x):
        words = e.split()
        if not words[0].startswith("t="):
            raise ScriptError(f"{src}: command {i + 1} {e!r}: must start with t=SECONDS")
        try:
            t = float(words[0][2:])
        except ValueError:
            raise ScriptError(f"{src}: command {i + 1} {e!r}: bad time {words[0]!r}") from None
        if len(words) < 2:
            raise ScriptError(f"{src}: command {i + 1} {e!r}: missing command after the time")
        cmds.append(_check(src, i, t, words[1].lower(), words[2:]))
    return sorted(cmds, key=lambda c: c.t)


def load_script(spec: str) -> list[ScriptCommand]:
    """``--script`` value: a YAML file path (``.yaml``/``.yml``) or the inline form."""
    if spec.endswith((".yaml", ".yml")) or os.path.isfile(spec):
        try:
            with open(spec, encoding="utf-8") as fh:
                data = yaml.safe_load(fh)
        except OSError as e:
            raise ScriptError(f"{spec}: cannot read: {e.strerror}") from None
        except yaml.YAMLError as e:
            raise ScriptError(f"{spec}: not valid YAML: {e}") from None
        if isinstance(data, str):
            return parse_script(data, spec)
        if not isinstance(data, list):
            raise ScriptError(f"{spec}: expected a list of {{t, cmd, args}} entries")
        cmds = []
        for i, item in enumerate(data):
            if not isinstance(item, dict) or set(item) - {"t", "cmd", "args"} or "cmd" not in item:
                raise ScriptError(f"{spec}: command {i + 1}: expected keys t, cmd, args; got {item!r}")
            args = item.get("args", [])
            args = args if isinstance(args, list) else [args]
            cmds.append(_check(spec, i, item.get("t", 0.0), str(item["cmd"]).lower(), args))
        return sorted(cmds, key=lambda c: c.t)
    return parse_script(spec)


@dataclass(slots=True)
class FlightScript:
    """Runs due commands against a commander; `quit_requested` is set by ``quit``."""

    commands: list[ScriptCommand]
    results: list[ScriptResult] = field(default_factory=list)
    quit_requested: bool = False
    _next: int = 0

    def run_due(self, t_rel: float, commander: Any) -> None:
        """Execute every command with t ≤ t_rel (called once per control tick)."""
        cmds = self.commands
        while self._next < len(cmds) and cmds[self._next].t <= t_rel + 1e-9:
            c = cmds[self._next]
            self._next += 1
            accepted, reason = self._call(c, commander)
            self.results.append(ScriptResult(t_rel, c, accepted, reason))
            if accepted:
                log.info("script %s: accepted at t=%.3f", c, t_rel)
            else:
                log.warning("script %s: refused at t=%.3f: %s", c, t_rel, reason)

    @property
    def refused(self) -> list[ScriptResult]:
        return [r for r in self.results if not r.accepted]

    @property
    def done(self) -> bool:
        return self._next >= len(self.commands)

    def _call(self, c: ScriptCommand, cmdr: Any) -> tuple[bool, str]:
        a = c.args
        if c.verb == "quit":
            self.quit_requested = True
            return True, ""
        if c.verb == "arm":
            r = cmdr.arm(force=bool(a))
        elif c.verb == "disarm":
            r = cmdr.disarm(force=bool(a))
        elif c.verb == "takeoff":
            r = cmdr.takeoff(a[0]) if a else cmdr.takeoff()
        elif c.verb == "goto":
            # MAVLink yaw (clockwise from north) → internal NWU yaw (counter-clockwise)
            yaw = -math.radians(a[3]) if len(a) > 3 else None
            r = cmdr.goto_local(a[0], a[1], a[2], yaw=yaw)
        elif c.verb == "land":
            r = cmdr.land()
        elif c.verb == "rtl":
            r = cmdr.return_to_launch()
        else:
            r = cmdr.hold()
        return bool(r.accepted), str(getattr(r, "reason", ""))
