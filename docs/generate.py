"""Rewrite the generated tables in docs/*.md from the code (``python docs/generate.py``).

Why: a table copied by hand into a document goes stale the day the code changes. Every table
that the code already holds as data (the parameter registry, the failsafe table, the command
handlers, the stream rates, the scenario keys, the command-line options) is written here between
marker comments::

    <!-- BEGIN GENERATED: NAME -->
    ...
    <!-- END GENERATED: NAME -->

``tests/unit/test_docs.py`` checks that every such block equals what this script gives today.
``python docs/generate.py --check`` does the same without writing (exit 1 if stale).

All imports of project code are in ``_load()`` below: modules are being moved (gcs_tools →
sitl_tools, the simulator-link code → simlink), and when a name moves only those lines change.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from types import SimpleNamespace

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
BLOCK_RE = re.compile(
    r"(<!-- BEGIN GENERATED: (?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- END GENERATED: (?P=name) -->)",
    re.S)


def _load() -> SimpleNamespace:
    """The one place that imports project code (see the module docstring)."""
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    from autopilot.app import DEFAULT_HOME, build_autopilot
    from autopilot.commander.failsafe import ACTION_NAMES, FAILSAFES
    from autopilot.mavlink import DEFAULT_RATES_HZ, MavlinkServices
    from autopilot.mavlink.adapter import CoreSnapshotSource
    from autopilot.mavlink.services import API_LINK_NAME, LINK_RATES_HZ
    from autopilot.mavlink.validate import limits_table
    from sitl_tools import scenario
    from vehicle_sim.sim_config import TOP_KEYS as PLANT_TOP_KEYS
    return SimpleNamespace(
        build_autopilot=build_autopilot, DEFAULT_HOME=DEFAULT_HOME,
        FAILSAFES=FAILSAFES, ACTION_NAMES=ACTION_NAMES,
        DEFAULT_RATES_HZ=DEFAULT_RATES_HZ, MavlinkServices=MavlinkServices,
        LINK_RATES_HZ=LINK_RATES_HZ, API_LINK_NAME=API_LINK_NAME,
        CoreSnapshotSource=CoreSnapshotSource, limits_table=limits_table,
        PLANT_TOP_KEYS=PLANT_TOP_KEYS, SCENARIO_TOP_KEYS=scenario.TOP_KEYS)


def _cell(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


# ------------------------------------------------------------------------------ parameters
def params_table(ns: SimpleNamespace) -> str:
    return ns.build_autopilot().registry.to_markdown()  # a fresh registry: defaults only


# ------------------------------------------------------------------------------- failsafes
def failsafe_table(ns: SimpleNamespace) -> str:
    reg = _parts(ns).registry

    def with_default(name: str) -> str:
        if name not in reg:
            return f"`{name}`"
        p = reg.spec(name)
        unit = f" {p.unit}" if p.unit else ""
        return f"`{name}` ({reg.get(name):g}{unit})"

    lines = ["| failsafe | trigger | trigger parameters (default) | action parameter | default action "
             "| clearing rule |", "|---|---|---|---|---|---|"]
    for s in ns.FAILSAFES:
        act = f"`{s.action_param}`" if s.action_param else "fixed"
        lines.append(
            f"| {_cell(s.title)} | {_cell(s.trigger)} | {', '.join(with_default(n) for n in s.params)} "
            f"| {act} | {_cell(s.default)} | {_cell(s.clearing)} |")
    return "\n".join(lines) + "\n"


def action_values(ns: SimpleNamespace) -> str:
    return ", ".join(f"{v} {n}" for v, n in sorted(ns.ACTION_NAMES.items())) + "\n"


# ------------------------------------------------------------------------- MAVLink services
_PARTS: list = []


def _parts(ns: SimpleNamespace):
    if not _PARTS:
        _PARTS.append(ns.build_autopilot())
    return _PARTS[0]


def _services(ns: SimpleNamespace):
    """The MAVLink services of a default autopilot, with no link (nothing is sent)."""
    p = _parts(ns)
    source = ns.CoreSnapshotSource(p.core, p.commander, tuple(ns.DEFAULT_HOME))
    return ns.MavlinkServices(p.registry, p.commander, source, [], restore_mission=False)


def _mav():
    from pymavlink.dialects.v20 import development
    return development


def command_table(ns: SimpleNamespace) -> str:
    svc = _services(ns)
    mav = _mav()
    handlers = getattr(svc.commands, "_handlers", {})
    lines = ["| command | id | handled in |", "|---|---|---|"]
    for cmd in svc.commands.supported():
        e = mav.enums["MAV_CMD"].get(cmd)
        name = e.name if e is not None else str(cmd)
        h = handlers.get(cmd)
        owner = getattr(h, "__self__", None)
        where = type(owner).__module__ if owner is not None else getattr(h, "__module__", "")
        lines.append(f"| `{name}` | {cmd} | `{where}` |")
    return "\n".join(lines) + "\n"


def message_handlers(ns: SimpleNamespace) -> str:
    svc = _services(ns)
    lines = ["| message in | handled in |", "|---|---|"]
    for name in sorted(svc.handlers):
        h = svc.handlers[name]
        owner = getattr(h, "__self__", None)
        where = type(owner).__module__ if owner is not None else getattr(h, "__module__", "")
        lines.append(f"| `{name}` | `{where}` |")
    return "\n".join(lines) + "\n"


def stream_table(ns: SimpleNamespace) -> str:
    mav = _mav()
    api = ns.LINK_RATES_HZ.get(ns.API_LINK_NAME, {})
    lines = ["| message | id | default rate [Hz] | on the API link [Hz] |", "|---|---|---|---|"]
    for msgid, hz in ns.DEFAULT_RATES_HZ.items():
        lines.append(f"| `{mav.mavlink_map[msgid].msgname}` | {msgid} | {hz:g} | {api.get(msgid, hz):g} |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- scenario keys
#: What each top-level key means. The key LIST comes from the code; a key the code accepts and
#: this dict does not describe stops the generator (so a new key cannot go undocumented).
SCENARIO_KEY_TEXT = {
    "name": ("file name", "free text, shown in reports"),
    "description": ('""', "free text"),
    "duration": ("60", "simulated seconds, (0, 3600]"),
    "seed": ("0", "base seed of every noise and gust stream (same seed → same flight, bit for bit)"),
    "vehicle": ("packaged `glmav.yaml`", "the vehicle description, path or inline mapping with `body`, "
                "`rotor`, `actuators`, `gear` (in a flight scenario: what the autopilot believes; the plant is "
                "this plus `mismatch`)"),
    "mismatch": ("none", "`inertia_scale` (plant J = s·J; the paper's ΔJ = 0.5 J is 1.5), `mass_scale`"),
    "actuators": ("the vehicle's", "overrides of the vehicle's `actuators` keys, for plant and model alike"),
    "physics_rate_hz": ("1000", "RK4 rate of the plant, 50–100000 Hz"),
    "initial": ("on the ground", "`pos`, `vel`, `euler`, `rates`, `rotor_speeds`, `swashplate` "
                "([model.md](model.md#initial-state))"),
    "disturbances": ("[]", "schedule of disturbance elements ([model.md](model.md#disturbances))"),
    "sensors": ("ideal", "`state` and `imu` sensor models ([model.md](model.md#sensors))"),
    "drag_coeff": ("0.025", "c of the quadratic drag [N·s²/m²]; acts only with wind or gusts"),
    "ground": ("true", "ground contact: the vehicle's `gear` (spring–damper feet, friction, crash thresholds) "
               "on flat ground, the CoM at z = 0 when resting ([model.md](model.md#ground-contact-ours))"),
    "controller": ("ftdo", "a name (`ftdo`, `none`, `eso`, `adaptive`, `pid`) or "
                   "{`name`, `gains` (mapping or YAML path), `rate_hz` (default 500, divides the physics rate)}"),
    "reference": ("hold ξ(0)", "one of `setpoint`, `waypoints`, `circle`, `helix`, `lemniscate`, `csv` "
                  "([below](#references))"),
    "estimator": ("truth", "the state the controller flies on: `truth` (the simulator's full state) or "
                  "`ekf`, or {`type`, `params`: EKF2_* overrides} ([estimation.md](estimation.md))"),
    "metrics": ("", "`window` [t0, t1] (default [T/4, T]), `settle_band` 0.05 m, `divergence_m` 20, "
                "`tilt_limit` 1.4 rad"),
    "sweep": ("", "variation sizes for `coax-sitl sweep`: `mass_error` 0.1, `inertia_error` 0.3, "
              "`amplitude_error` 0.3, `onset_jitter_s` 2, `wind_error` 0.3, `success_rms_m` 0.05 "
              "([below](#sweeps))"),
    "inertia_scale": ("1.0", "plant J_true = s·J (the controller keeps J)"),
    "battery": ("2200 mAh 3S, full", "battery model keys ([model.md](model.md#battery))"),
    "failures": ("[]", "scheduled failure injection ([safety.md](safety.md#failure-injection))"),
}


def _key_table(keys: set[str] | frozenset[str], order: list[str]) -> str:
    missing = sorted(k for k in keys if k not in SCENARIO_KEY_TEXT)
    if missing:
        raise SystemExit(f"docs/generate.py: undocumented scenario keys {missing}: describe them in "
                         "SCENARIO_KEY_TEXT")
    ranked = sorted(keys, key=lambda k: (order.index(k) if k in order else len(order), k))
    lines = ["| key | default | meaning |", "|---|---|---|"]
    for k in ranked:
        default, text = SCENARIO_KEY_TEXT[k]
        lines.append(f"| `{k}` | {default} | {text} |")
    return "\n".join(lines) + "\n"


def scenario_keys(ns: SimpleNamespace) -> str:
    return _key_table(set(ns.SCENARIO_TOP_KEYS), list(SCENARIO_KEY_TEXT))


def plant_keys(ns: SimpleNamespace) -> str:
    return _key_table(set(ns.PLANT_TOP_KEYS), list(SCENARIO_KEY_TEXT))


# --------------------------------------------------------------------------- command lines
class _Grabbed(Exception):
    pass


def attack_table(ns: SimpleNamespace) -> str:  # noqa: ARG001 - reads the tests' record only
    """docs/data/attacks.json (written by the attack tests: tests/support/attack_record.py)."""
    import json
    data = json.loads((DOCS / "data" / "attacks.json").read_text(encoding="utf-8"))
    if not data:
        return "(no attack results recorded yet)\n"
    rows = ["| id | attack | result | figures |", "|---|---|---|---|"]
    for key in sorted(data):
        e = data[key]
        figs = ", ".join(f"{k} {v}" for k, v in e["figures"].items())
        rows.append(f"| {_cell(key)} | {_cell(e['attack'])} | {_cell(e['result'])} | {_cell(figs)} |")
    return "\n".join(rows) + "\n"


def failure_table(ns: SimpleNamespace) -> str:  # noqa: ARG001 - reads failure_inject only
    """MAV_CMD_INJECT_FAILURE's units × types (autopilot.mavlink.failure_inject TABLE / EFFECT)."""
    from autopilot.mavlink import failure_inject as fi

    mav = fi.M
    inst = {mav.FAILURE_UNIT_SYSTEM_MOTOR: "1 upper, 2 lower, 0 both",
            mav.FAILURE_UNIT_SYSTEM_SERVO: "1 δcx, 2 δcy, 0 both"}
    rows = ["| unit | type | instance | what it does, and what answers it |", "|---|---|---|---|"]
    for (unit, typ), effect in sorted(fi.EFFECT.items()):
        u = mav.enums["FAILURE_UNIT"][unit].name.removeprefix("FAILURE_UNIT_")
        t = mav.enums["FAILURE_TYPE"][typ].name.removeprefix("FAILURE_TYPE_")
        i = inst.get(unit, "–" if unit == mav.FAILURE_UNIT_SENSOR_GPS else "1 (0 = all)")
        rows.append(f"| `{u}` | `{t}` | {i} | {_cell(effect)} |")
    rows.append("| each of these | `OK` | as above | that unit restored (its failures cleared) |")
    return "\n".join(rows) + "\n"


def console_scripts() -> dict[str, str]:
    """``name → module:function`` from pyproject.toml's [project.scripts] (tomllib needs 3.11)."""
    toml = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    section = toml.split("[project.scripts]", 1)[1].split("\n[", 1)[0]
    return dict(re.findall(r'^([\w-]+)\s*=\s*"([\w.:]+)"', section, re.M))


def _parser_of(entry: str) -> argparse.ArgumentParser:
    """The parser a console script's main() builds, caught at its parse_args call."""
    mod, fn = entry.split(":")
    grabbed: list[argparse.ArgumentParser] = []

    def grab(self, *a, **k):
        grabbed.append(self)
        raise _Grabbed

    saved = argparse.ArgumentParser.parse_args, argparse.ArgumentParser.parse_known_args
    argparse.ArgumentParser.parse_args = grab  # type: ignore[method-assign]
    argparse.ArgumentParser.parse_known_args = grab  # type: ignore[method-assign]
    try:
        getattr(importlib.import_module(mod), fn)(["--help"])
    except _Grabbed:
        pass
    finally:
        argparse.ArgumentParser.parse_args, argparse.ArgumentParser.parse_known_args = saved
    if not grabbed:
        raise SystemExit(f"docs/generate.py: {entry} never called parse_args")
    return grabbed[0]


def _walk(prog: str, p: argparse.ArgumentParser) -> Iterator[tuple[str, argparse.ArgumentParser]]:
    yield prog, p
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            seen: set[int] = set()
            for name, sub in a.choices.items():
                if id(sub) not in seen:
                    seen.add(id(sub))
                    yield from _walk(f"{prog} {name}", sub)


def _help_text(p: argparse.ArgumentParser, a: argparse.Action) -> str:
    if not a.help:
        return ""
    try:
        return p._get_formatter()._expand_help(a)
    except (KeyError, TypeError, ValueError):
        return a.help


def _option_rows(p: argparse.ArgumentParser) -> list[str]:
    rows = []
    for a in p._actions:
        if isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        if a.option_strings:
            name = ", ".join(a.option_strings)
            if a.nargs != 0:
                meta = a.metavar if a.metavar is not None else a.dest.upper()
                meta = " ".join(meta) if isinstance(meta, tuple) else meta
                name += f" {meta}"
        else:
            name = a.metavar if isinstance(a.metavar, str) else a.dest
            if a.choices and a.metavar is None:
                name = "{" + ",".join(map(str, a.choices)) + "}"
        default = a.default
        hidden = default is None or default is False or default is argparse.SUPPRESS or default == []
        shown = "" if hidden or a.nargs == 0 else default
        rows.append(f"| `{_cell(name)}` | {_cell(shown)} | {_cell(_help_text(p, a))} |")
    return rows


def cli_reference(ns: SimpleNamespace) -> str:  # noqa: ARG001 - uses the console scripts only
    out: list[str] = []
    for script, entry in console_scripts().items():
        for prog, p in _walk(script, _parser_of(entry)):
            out.append(f"#### `{prog}`\n")
            if p.description:
                out.append(f"{p.description.strip()}\n")
            rows = _option_rows(p)
            if rows:
                out.append("| option | default | meaning |\n|---|---|---|\n" + "\n".join(rows) + "\n")
    return "\n".join(out)


# ------------------------------------------------------------------------------ the driver
GENERATORS: dict[str, Callable[[SimpleNamespace], str]] = {
    "params": params_table,
    "failsafes": failsafe_table,
    "failsafe-actions": action_values,
    "commands": command_table,
    "message-handlers": message_handlers,
    "streams": stream_table,
    "scenario-keys": scenario_keys,
    "plant-keys": plant_keys,
    "cli": cli_reference,
    "attacks": attack_table,
    "failure-injection": failure_table,
    "input-limits": lambda ns: ns.limits_table(),
}


def generated() -> dict[str, str]:
    """Every generated block's expected text, by name."""
    ns = _load()
    return {name: fn(ns) for name, fn in GENERATORS.items()}


def blocks(text: str) -> Iterator[tuple[str, str]]:
    for m in BLOCK_RE.finditer(text):
        yield m.group("name"), m.group("body")


def rewrite(text: str, expected: dict[str, str]) -> str:
    def sub(m: re.Match) -> str:
        name = m.group("name")
        if name not in expected:
            raise SystemExit(f"docs/generate.py: unknown generated block {name!r}")
        return m.group(1) + expected[name] + m.group(4)
    return BLOCK_RE.sub(sub, text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only report stale blocks (exit 1)")
    args = ap.parse_args(argv)
    expected = generated()
    stale = []
    for path in sorted(DOCS.glob("*.md")):
        old = path.read_text(encoding="utf-8")
        new = rewrite(old, expected)
        if new != old:
            stale.append(path.name)
            if not args.check:
                path.write_text(new, encoding="utf-8")
    verb = "stale" if args.check else "rewritten"
    print(f"{verb}: {', '.join(stale)}" if stale else "all generated blocks are current")
    return 1 if (stale and args.check) else 0


if __name__ == "__main__":
    sys.exit(main())
