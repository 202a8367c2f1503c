"""Scenario files for `coax-sitl run / reproduce / sweep`: one YAML describing the vehicle and its
mismatch, the plant side (initial state, disturbances, sensors, rates) and the autopilot side
(controller + gains, control rate, reference), the duration, seed and metrics window.

Why one file with two halves: a scenario is an experiment, and it must give the same flight in
one process and over UDP, so the plant half is handed unchanged to `vehicle_sim.sim_config`
(validated there; nothing is defined twice) and the autopilot half is validated here, both with
`vehicle_sim.schema` errors naming the file, the key and the allowed range.

Top-level keys (all optional except where noted):

| key | default | meaning |
|---|---|---|
| `name`, `description` | file stem, "" | free text |
| `duration` | 60 | simulated seconds, (0, 3600] |
| `seed` | 0 | seed of every random stream (noise, gusts), integer ≥ 0 |
| `vehicle` | packaged glmav.yaml | nominal vehicle (path relative to this file, or a mapping): what the autopilot believes |
| `mismatch` | none | plant ≠ model: `inertia_scale` (J_true = s·J, scalar or 3-vector; the paper's ΔJ = 0.5 J is 1.5), `mass_scale` (m_true = s·m) |
| `actuators` | the vehicle's | overrides of the vehicle's `actuators` keys (omega_min/max, delta_max, lags), for plant and model alike |
| `physics_rate_hz`, `initial`, `disturbances`, `sensors`, `drag_coeff`, `ground`, `failures` | | plant side: `vehicle_sim.sim_config` keys, passed through (`sensors.suite` `ideal`/`realistic`, `sensors.mag`/`baro`/`gps` select or turn off the simulated sensors: docs/model.md#sensors) |
| `estimator` | truth | the state the controller flies on: `truth` (the paper's full state) or `ekf`, or {`type`, `params`: EKF2_* overrides} (docs/estimation.md) |
| `controller` | ftdo | a name (ftdo, none, eso, adaptive, pid) or {`name`, `gains` (mapping or YAML path), `rate_hz` (default 500; must divide physics_rate_hz)} |
| `reference` | hold ξ(0) | {`type`: setpoint, waypoints, circle, helix, lemniscate, csv, ...}; see `_reference` |
| `metrics` | | {`window`: [t0, t1] (default [duration/4, duration]), `settle_band` 0.05 m, `divergence_m` 20, `tilt_limit` 1.4 rad} |
| `sweep` | | variation ranges for `coax-sitl sweep` (see `sitl_tools.sweep.SweepSpec`) |

The run is armed and flying from t = 0 (the paper's cases start in the air at ξ(0) = [0, 0, 0.5]),
with the reference sampled at absolute simulated time, like the disturbance schedule.
"""

from __future__ import annotations

import copy
import csv
import math
import os
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import yaml

from autopilot.guidance import Limits
from gcs_tools.references import Curve, Phase, SetPoint, Table, Waypoints, Yaw
from vehicle_sim.schema import ConfigError, Node, load_yaml
from vehicle_sim.sim_config import SimConfig, load_config
from vehicle_sim.vehicle import vehicle_from_dict

Vec3 = tuple[float, float, float]

PLANT_KEYS = ("physics_rate_hz", "initial", "disturbances", "sensors", "drag_coeff", "ground", "failures")
TOP_KEYS = {
    "name", "description", "duration", "seed", "vehicle", "mismatch", "actuators", *PLANT_KEYS,
    "controller", "reference", "metrics", "sweep", "estimator",
}
CONTROLLERS = ("ftdo", "none", "eso", "adaptive", "pid")
REFERENCE_TYPES = ("setpoint", "waypoints", "circle", "helix", "lemniscate", "csv")


@dataclass(frozen=True)
class ControllerSpec:
    name: str = "ftdo"
    gains: dict[str, Any] | str | None = None  # mapping or absolute YAML path
    rate_hz: float = 500.0


@dataclass(frozen=True)
class EstimatorSpec:
    type: str = "truth"  # autopilot.estimation.ESTIMATORS
    params: dict[str, float] = field(default_factory=dict)  # EKF2_* overrides


@dataclass(frozen=True)
class MetricsSpec:
    window: tuple[float, float]  # [t0, t1] of the RMS / max / estimate metrics [s]
    settle_band: float = 0.05  # ‖ξ − ξd‖ band for the settling time [m]
    divergence_m: float = 20.0  # ‖ξ − ξd‖ beyond this ends the run as diverged [m]
    tilt_limit: float = 1.4  # tilt beyond this ends the run as diverged [rad]
    # disturbance switch-on times [s]: the scorer reports the peak error after each one (a
    # window that starts after an onset would leave out the transient it causes)
    onsets: tuple[float, ...] = ()


@dataclass
class Scenario:
    """A validated scenario. `data` is the raw mapping (sweeps vary it and re-validate)."""

    name: str
    description: str
    file: str
    base_dir: str | None
    data: dict[str, Any]
    duration: float
    seed: int
    vehicle: dict[str, Any]  # the autopilot's nominal vehicle mapping
    plant: dict[str, Any]  # the vehicle_sim scenario mapping (vehicle inlined)
    sim_config: SimConfig
    controller: ControllerSpec
    reference: Any  # an object with sample(t) -> Reference (gcs_tools.references)
    reference_type: str
    metrics: MetricsSpec
    sweep: Node
    extra: dict[str, Any] = field(default_factory=dict)
    estimator: EstimatorSpec = field(default_factory=EstimatorSpec)

    @property
    def exchange_hz(self) -> float:
        """One simulator-link exchange per control tick."""
        return self.controller.rate_hz

    def with_controller(self, name: str, gains: dict | str | None = None) -> Scenario:
        """The same experiment flown by another controller (its packaged gains unless given);
        an unknown name is the option's error (``--controller``), not the file's."""
        from autopilot.control import CONTROLLER_NAMES

        if name not in CONTROLLER_NAMES:
            raise ConfigError("--controller", "", f"unknown controller {name!r}; one of "
                              f"{', '.join(CONTROLLER_NAMES)}")
        d = copy.deepcopy(self.data)
        c = d.get("controller")
        rate = c.get("rate_hz") if isinstance(c, dict) else None
        d["controller"] = {"name": name, **({"rate_hz": rate} if rate is not None else {}),
                           **({"gains": gains} if gains is not None else {})}
        return load_scenario(d, self.file, self.base_dir)


# ------------------------------------------------------------------------------------------------
def _packaged_vehicle() -> tuple[dict[str, Any], str]:
    ref = resources.files("vehicle_sim").joinpath("data", "glmav.yaml")
    return yaml.safe_load(ref.read_text(encoding="utf-8")), str(ref)


def _resolve(base_dir: str | None, p: str) -> str:
    return p if os.path.isabs(p) or base_dir is None else os.path.join(base_dir, p)


def _vehicle(root: Node, base_dir: str | None) -> dict[str, Any]:
    """The nominal vehicle mapping with the scenario's actuator overrides applied."""
    raw = root.raw("vehicle")
    if raw is None:
        veh, _src = _packaged_vehicle()
    elif isinstance(raw, str):
        path = _resolve(base_dir, raw)
        veh = dict(load_yaml(path))
    elif isinstance(raw, dict):
        veh = copy.deepcopy(raw)
    else:
        raise root.error("vehicle", f"must be a file path or a mapping, got {type(raw).__name__}")
    veh = copy.deepcopy(dict(veh))
    over = root.get_section("actuators")
    if over.data:
        base = veh.get("actuators")
        if not isinstance(base, dict):
            raise root.error("vehicle", "has no actuators section to override")
        for k, v in over.data.items():
            if k not in base:
                raise over.error(str(k), f"unknown key; allowed keys here: {', '.join(sorted(base))}")
            base[k] = v
    vehicle_from_dict(veh, f"{root.file}: vehicle")  # the plant's vehicle schema (ranges)
    return veh


def _plant(root: Node, veh: dict[str, Any], seed: int) -> dict[str, Any]:
    mm = root.get_section("mismatch")
    mm.reject_unknown({"inertia_scale", "mass_scale"})
    mass_scale = mm.get_float("mass_scale", 1.0, lo=0.2, hi=5.0)
    iscale = mm.get_vec("inertia_scale", 3, (1.0, 1.0, 1.0), lo=0.1, hi=10.0, scalar_ok=True)
    pveh = copy.deepcopy(veh)
    pveh["body"]["mass"] = float(pveh["body"]["mass"]) * mass_scale
    plant: dict[str, Any] = {"vehicle": pveh, "inertia_scale": list(iscale), "seed": seed}
    for k in PLANT_KEYS:
        if k in root.data:
            plant[k] = copy.deepcopy(root.data[k])
    if "name" in root.data:
        plant["name"] = root.data["name"]
    return plant


def _controller(root: Node, base_dir: str | None, phys: float) -> ControllerSpec:
    raw = root.raw("controller", "ftdo")
    if isinstance(raw, str):
        name = root.get_str("controller", "ftdo", choices=CONTROLLERS)
        return ControllerSpec(name)
    c = root.get_section("controller")
    c.reject_unknown({"name", "gains", "rate_hz"})
    name = c.get_str("name", "ftdo", choices=CONTROLLERS)
    rate = c.get_float("rate_hz", 500.0, lo=10.0, hi=phys)
    ratio = phys / rate
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise c.error("rate_hz", f"must divide physics_rate_hz = {phys:g} (e.g. {phys / 2:g}), got {rate:g}")
    g = c.raw("gains")
    gains: dict | str | None
    if g is None:
        gains = None
    elif isinstance(g, str):
        gains = _resolve(base_dir, g)
        if not os.path.isfile(gains):
            raise c.error("gains", f"no such gains file {gains!r}")
    elif isinstance(g, dict):
        gains = copy.deepcopy(g)
    else:
        raise c.error("gains", f"must be a mapping or a YAML path, got {type(g).__name__}")
    return ControllerSpec(name, gains, rate)


def _yaw(n: Node) -> Yaw:
    raw = n.raw("yaw", 0.0)
    if not isinstance(raw, dict):
        return Yaw(n.get_float("yaw", 0.0, lo=-math.pi, hi=math.pi))
    y = n.get_section("yaw")
    y.reject_unknown({"psi0", "rate", "amplitude", "omega"})
    return Yaw(y.get_float("psi0", 0.0, lo=-math.pi, hi=math.pi),
               y.get_float("rate", 0.0, lo=-10.0, hi=10.0),
               y.get_float("amplitude", 0.0, lo=0.0, hi=math.pi),
               y.get_float("omega", 0.0, lo=0.0, hi=50.0))


def _limits(n: Node) -> Limits:
    d = Limits()
    n.reject_unknown({"v_xy", "v_up", "v_down", "a_xy", "a_z", "j_max"})
    kw = {k: n.get_float(k, getattr(d, k), lo=0.0, hi=50.0, lo_open=True)
          for k in ("v_xy", "v_up", "v_down", "a_xy", "a_z", "j_max")}
    return Limits(**kw, yaw_rate=d.yaw_rate, yaw_acc=d.yaw_acc)


def _csv_table(n: Node, base_dir: str | None) -> Table:
    path = _resolve(base_dir, n.get_str("file"))
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as e:
        raise n.error("file", f"cannot read {path!r} ({e.strerror})") from None
    if not rows or [h.strip() for h in rows[0][:4]] != ["t", "x", "y", "z"]:
        raise n.error("file", f"{path}: the header must be t,x,y,z[,yaw] (NWU metres, rad)")
    ncol = 5 if len(rows[0]) > 4 and rows[0][4].strip() == "yaw" else 4
    data: list[list[float]] = [[] for _ in range(ncol)]
    for i, r in enumerate(rows[1:], start=2):
        try:
            vals = [float(r[k]) for k in range(ncol)]
        except (ValueError, IndexError):
            raise n.error("file", f"{path}: line {i}: expected {ncol} numbers, got {r!r}") from None
        if not all(math.isfinite(v) for v in vals):
            raise n.error("file", f"{path}: line {i}: values must be finite")
        for k in range(ncol):
            data[k].append(vals[k])
    t = data[0]
    if len(t) < 2 or any(b <= a for a, b in zip(t, t[1:], strict=False)):
        raise n.error("file", f"{path}: needs ≥ 2 rows with strictly increasing t")
    return Table.fit(t, data[1:])


def _reference(root: Node, base_dir: str | None, start: Vec3) -> tuple[Any, str]:
    n = root.get_section("reference")
    kind = n.get_str("type", "setpoint", choices=REFERENCE_TYPES)
    common = {"type", "yaw"}
    if kind == "setpoint":
        n.reject_unknown(common | {"pos", "blend_s"})
        pos = n.get_vec("pos", 3, start, lo=-1e4, hi=1e4)
        blend = n.get_float("blend_s", 0.0, lo=0.0, hi=600.0)
        return SetPoint(pos, _yaw(n), start, blend), kind  # type: ignore[arg-type]
    if kind == "waypoints":
        n.reject_unknown(common | {"points", "hold_s", "limits"})
        raw = n.get_list("points", default_empty=False)
        if len(raw) < 1:
            raise n.error("points", "needs at least one point [x, y, z]")
        pts = [Node({"p": p}, n.file, n.key("points")).get_vec("p", 3, lo=-1e4, hi=1e4) for p in raw]
        hold = n.get_float("hold_s", 1.0, lo=0.0, hi=3600.0)
        lim = _limits(n.get_section("limits"))
        return Waypoints.plan([start, *pts], hold, lim, _yaw(n)), kind  # type: ignore[list-item]
    if kind == "csv":
        n.reject_unknown({"type", "file"})
        return _csv_table(n, base_dir), kind
    keys = common | {"start", "radius", "omega", "phase0", "ramp_s"}
    if kind == "helix":
        keys |= {"climb"}
    n.reject_unknown(keys)
    return Curve(
        kind,
        n.get_vec("start", 3, start, lo=-1e4, hi=1e4),  # type: ignore[arg-type]
        n.get_float("radius", 1.0, lo=0.0, hi=1e3, lo_open=True),
        n.get_float("omega", 0.5, lo=0.0, hi=20.0, lo_open=True),
        n.get_float("climb", 0.0, lo=-10.0, hi=10.0),
        n.get_float("phase0", 0.0, lo=-math.pi, hi=math.pi),
        Phase(0.0, n.get_float("ramp_s", 0.0, lo=0.0, hi=600.0)),
        _yaw(n),
    ), kind


def _estimator(root: Node) -> EstimatorSpec:
    """`estimator: ekf` or {type, params}; the params are checked against the registry's
    EKF2_* definitions (name and range), so a bad value fails at load time naming the key."""
    from autopilot.estimation import ESTIMATORS, define_estimator_params
    from autopilot.params import ParamError, ParamRegistry

    if not isinstance(root.raw("estimator", "truth"), dict):
        return EstimatorSpec(root.get_str("estimator", "truth", choices=ESTIMATORS))
    n = root.get_section("estimator")
    n.reject_unknown({"type", "params"})
    kind = n.get_str("type", "truth", choices=ESTIMATORS)
    raw = n.raw("params", {}) or {}
    if not isinstance(raw, dict):
        raise n.error("params", f"must be a mapping of EKF2_* names to values, got {type(raw).__name__}")
    reg = ParamRegistry()
    define_estimator_params(reg)
    params: dict[str, float] = {}
    for k, v in raw.items():
        if not (isinstance(k, str) and k.startswith("EKF2_") and k in reg):
            raise n.error("params", f"unknown estimator parameter {k!r}")
        try:
            params[k] = reg.set(k, v)
        except ParamError as e:
            raise n.error("params", str(e)) from None
    return EstimatorSpec(kind, params)


def _metrics(root: Node, duration: float, onsets: tuple[float, ...]) -> MetricsSpec:
    n = root.get_section("metrics")
    n.reject_unknown({"window", "settle_band", "divergence_m", "tilt_limit"})
    w = n.get_vec("window", 2, (0.25 * duration, duration), lo=0.0, hi=duration)
    if w[1] <= w[0]:
        raise n.error("window", f"must be [t0, t1] with t0 < t1 ≤ duration = {duration:g}, got {list(w)}")
    return MetricsSpec(
        (w[0], w[1]),
        n.get_float("settle_band", 0.05, lo=0.0, hi=100.0, lo_open=True),
        n.get_float("divergence_m", 20.0, lo=0.0, hi=1e4, lo_open=True),
        n.get_float("tilt_limit", 1.4, lo=0.1, hi=math.pi),
        tuple(t for t in onsets if t < duration),
    )


def load_scenario(data: Any, file: str = "<scenario>", base_dir: str | None = None) -> Scenario:
    """Validate a scenario mapping; raises `ConfigError` naming the file, key and allowed range."""
    root = Node.root(data, file)
    root.reject_unknown(TOP_KEYS)
    name = root.get_str("name", os.path.splitext(os.path.basename(file))[0] or "scenario")
    desc = root.get_str("description", "")
    duration = root.get_float("duration", 60.0, lo=0.0, hi=3600.0, lo_open=True)
    seed = root.get_int("seed", 0, lo=0)
    veh = _vehicle(root, base_dir)
    plant = _plant(root, veh, seed)
    sim_cfg = load_config(plant, file, base_dir)  # plant keys validated by vehicle_sim
    ctl = _controller(root, base_dir, sim_cfg.physics_rate_hz)
    ref, kind = _reference(root, base_dir, sim_cfg.initial.pos)
    met = _metrics(root, duration, sim_cfg.disturbance_onsets)
    sweep = root.get_section("sweep")
    est = _estimator(root)
    scn = Scenario(name, desc, file, base_dir, copy.deepcopy(dict(root.data)), duration, seed,
                   veh, plant, sim_cfg, ctl, ref, kind, met, sweep, estimator=est)
    _check_controller(scn)
    return scn


def _check_controller(scn: Scenario) -> None:
    """Build the controller once so that bad gains fail at load time, naming the key."""
    from autopilot.control import AirframeModel, make_controller
    from autopilot.control.airframe import ConfigError as ControlConfigError

    try:
        make_controller(scn.controller.name, AirframeModel.from_dict(scn.vehicle, scn.file),
                        scn.controller.gains)
    except (ControlConfigError, ValueError) as e:
        raise ConfigError(scn.file, "controller.gains", str(e)) from None


def load_scenario_file(path: str) -> Scenario:
    """A scenario YAML file; relative paths in it are resolved against its directory."""
    return load_scenario(dict(load_yaml(path)), path, os.path.dirname(os.path.abspath(path)))


# ------------------------------------------------------------------------------------------------
def scenario_dir() -> str:
    """Directory of the shipped scenarios (`sitl_tools/data/scenarios`)."""
    return str(resources.files("sitl_tools").joinpath("data", "scenarios"))


def shipped_scenarios() -> list[str]:
    return sorted(f[:-5] for f in os.listdir(scenario_dir()) if f.endswith(".yaml"))


def find_scenario(spec: str) -> str:
    """A file path, or the name of a shipped scenario (``paper_b``)."""
    if os.path.isfile(spec):
        return spec
    p = os.path.join(scenario_dir(), spec if spec.endswith(".yaml") else f"{spec}.yaml")
    if os.path.isfile(p):
        return p
    raise ConfigError(spec, "", f"no such file, and not a shipped scenario ({', '.join(shipped_scenarios())})")


__all__ = [
    "ControllerSpec", "MetricsSpec", "Scenario", "find_scenario", "load_scenario",
    "load_scenario_file", "scenario_dir", "shipped_scenarios",
]
