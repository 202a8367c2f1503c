"""The controller's gains and the controller choice as parameters of the one registry.

Why a separate module: the control core is pure and knows nothing of the registry; this layer
maps every gain of every controller's schema (`autopilot.control.gains.GainField`) to `CTL_*` /
`PID_*` parameters (a 3-vector gain [x, y, z] becomes `_X`, `_Y`, `_Z`), and applies changes
live: a gain change goes through `Controller.set_gains` (bumpless), a `CTL_TYPE` change builds
the new controller and hands over with `Controller.handover` (bumpless too). Both take effect
between two control ticks, because parameter sets arrive from the ground-station poll, which
runs in the loop's thread after the tick.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from autopilot.control import CONTROLLER_NAMES, AirframeModel, Controller, make_controller
from autopilot.control.gains import GainField
from autopilot.control.registry import _CLASSES
from autopilot.params import ParamRegistry

if TYPE_CHECKING:
    from autopilot.control.types import Reference
    from autopilot.sensors import SensorInput

#: (t, measurement, reference) of the last tick, or None before the first one
Context = tuple[float, "SensorInput", "Reference"]

log = logging.getLogger(__name__)

# gain field → parameter stem (≤ 14 characters so `_X` fits in MAVLink's 16).
# dt_nominal and dt_max are loop timing, not tuning: they stay in the gains files only.
STEMS: dict[str, str] = {
    "K1": "CTL_K1", "K2": "CTL_K2", "K3": "CTL_K3", "K4": "CTL_K4",
    "lambda0": "CTL_LAM0", "lambda1": "CTL_LAM1", "lambda2": "CTL_LAM2", "lambda3": "CTL_LAM3",
    "sigma1": "CTL_SIGMA1",
    "filter_wn": "CTL_FILT_WN", "filter_zeta": "CTL_FILT_ZETA",
    "tilt_max": "CTL_TILT_MAX", "min_vert_acc": "CTL_MIN_VACC",
    "exact_mixer": "CTL_EXACT_MIX", "combined_tilt": "CTL_COMB_TILT",
    "bumpless_tau": "CTL_BUMP_TAU",
    "eso_w_trans": "CTL_ESO_WT", "eso_w_rot": "CTL_ESO_WR",
    "adapt_g_trans": "CTL_ADP_GT", "adapt_g_rot": "CTL_ADP_GR", "adapt_leak": "CTL_ADP_LEAK",
    "adapt_max_trans": "CTL_ADP_MAXT", "adapt_max_rot": "CTL_ADP_MAXR",
    "pos_p": "PID_POS_P", "vel_max": "PID_VEL_MAX", "vel_p": "PID_VEL_P", "vel_i": "PID_VEL_I",
    "vel_d": "PID_VEL_D", "vel_i_max": "PID_VEL_IMAX", "att_p": "PID_ATT_P",
    "rate_p": "PID_RATE_P", "rate_i": "PID_RATE_I", "rate_d": "PID_RATE_D",
    "rate_i_max": "PID_RATE_IMAX", "d_lpf_tau": "PID_DLPF_TAU",
}
AXES = ("_X", "_Y", "_Z")
TYPE_PARAM = "CTL_TYPE"


def param_names(field: str, size: int) -> list[str]:
    stem = STEMS[field]
    return [stem + a for a in AXES] if size == 3 else [stem]


def _fields(airframe: AirframeModel) -> dict[str, tuple[GainField, Any]]:
    """Every tunable gain field of every controller → (GainField, packaged default)."""
    out: dict[str, tuple[GainField, Any]] = {}
    for name in CONTROLLER_NAMES:
        defaults = make_controller(name, airframe).gains
        for f in _CLASSES[name].schema:
            if f.name in STEMS and f.name not in out:
                out[f.name] = (f, defaults[f.name])
    return out


def define_controller_params(registry: ParamRegistry, airframe: AirframeModel, default_type: str,
                             gains: dict[str, Any]) -> dict[str, tuple[GainField, Any]]:
    """Define CTL_TYPE and every gain parameter; `gains` are the active controller's values."""
    registry.define(TYPE_PARAM, "enum", CONTROLLER_NAMES.index(default_type),
                    description="Controller: " + ", ".join(
                        f"{i} {n}" for i, n in enumerate(CONTROLLER_NAMES)),
                    choices=dict(enumerate(CONTROLLER_NAMES)))
    fields = _fields(airframe)
    for fname, (f, default) in fields.items():
        value = gains.get(fname, default)
        users = [n for n in CONTROLLER_NAMES if any(g.name == fname for g in _CLASSES[n].schema)]
        desc = f"{f.description} ({', '.join(users)})"
        if f.size == 0:
            registry.define(STEMS[fname], "bool", bool(value), description=desc)
            continue
        lo = math.nextafter(f.lo, math.inf) if f.lo_open else f.lo
        values = value if f.size == 3 else (value,)
        for pname, v in zip(param_names(fname, f.size), values, strict=True):
            registry.define(pname, "float", float(v), lo, f.hi, description=desc)
    return fields


class ControllerParams:
    """Keeps the loop's controller in step with the CTL_* parameters."""

    def __init__(self, registry: ParamRegistry, airframe: AirframeModel,
                 get_controller: Callable[[], Controller],
                 set_controller: Callable[[Controller], None],
                 get_context: Callable[[], Context | None]) -> None:
        self.registry = registry
        self.airframe = airframe
        self._get = get_controller
        self._set = set_controller
        self._context = get_context  # (t, measurement, reference) of the last tick, or None
        ctl = get_controller()
        self.fields = define_controller_params(registry, airframe, ctl.name, ctl.gains)
        self._owner: dict[str, str] = {}
        for fname, (f, _d) in self.fields.items():
            for pname in param_names(fname, f.size):
                self._owner[pname] = fname
                registry.on_change(pname, self._on_gain)
        registry.on_change(TYPE_PARAM, self._on_type)

    def gains_for(self, name: str) -> dict[str, Any]:
        """The parameter values of every gain controller `name` has."""
        out: dict[str, Any] = {}
        for f in _CLASSES[name].schema:
            if f.name not in self.fields:
                continue
            vals = [self.registry.get(p) for p in param_names(f.name, f.size)]
            out[f.name] = bool(vals[0]) if f.size == 0 else (
                tuple(float(v) for v in vals) if f.size == 3 else float(vals[0]))
        return out

    def _on_gain(self, pname: str, _old: Any, _new: Any) -> None:
        ctl = self._get()
        fname = self._owner[pname]
        if not any(f.name == fname for f in ctl.schema):
            return  # a gain of another controller: used when that one is selected
        ctl.set_gains({fname: self.gains_for(ctl.name)[fname]})

    def _on_type(self, _pname: str, _old: Any, new: Any) -> None:
        name = CONTROLLER_NAMES[int(new)]
        old = self._get()
        if old.name == name:
            return
        ctl = make_controller(name, self.airframe, self.gains_for(name))
        ctx = self._context()
        if ctx is not None:
            t, meas, ref = ctx
            ctl.handover(old, t, meas, ref)
        self._set(ctl)
        log.info("controller switched from %s to %s", old.name, name)
