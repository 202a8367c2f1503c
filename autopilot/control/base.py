"""What every controller shares: timing, non-finite guard, bumpless gain changes.

A controller is one stage of the loop (docs/architecture.md, "The loop"): `reset(t,
measurement)`; `update(t, measurement, reference)` → the `Wrench` (Tz, Γa) it wants, or None to
hold; then `commit(mix)` with what the mixer stage achieved of it, which advances the states (the
observers integrate the achieved wrench, and the saturated axes are frozen). `internals` is
refreshed every tick, `set_gains(dict)` changes gains in flight. No clocks: dt is the difference
of successive `t` (the first tick after reset uses the configured `dt_nominal`); dt is clipped to
[0, dt_max] so a stall cannot kick the integrators.

Non-finite input (NaN/inf in the measurement, the reference or t) or a non-finite computed
wrench never reaches the actuators: `update` returns None (the loop holds its last safe command),
the states stay untouched, `internals.held_last_command` is set, and one warning is logged per
episode (and one info line when inputs are finite again).

Bumpless gains: `set_gains` evaluates the control law at the last inputs with the old and the new
gains and adds the difference to (Tz, Γa) as an offset that decays with time constant
`bumpless_tau`, so the command is continuous when gains change; observer integrals are rescaled
so their estimate ϑ is continuous too.
"""

from __future__ import annotations

import logging
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

from .airframe import AirframeModel
from .gains import GainField, GainValue, load_gains, parse_gains, scalar
from .mixer import MixerSettings, MixResult, flags_from_mask
from .types import ZERO3, AttitudeTarget, ControllerInternals, Measurement, Reference, Vec3, Wrench

log = logging.getLogger(__name__)

COMMON_GAINS: tuple[GainField, ...] = (
    GainField("dt_nominal", 1, 0.0, 1.0, "dt of the first tick after reset [s]", lo_open=True),
    GainField("dt_max", 1, 0.0, 1.0, "largest dt integrated in one tick [s]", lo_open=True),
    GainField("tilt_max", 1, 0.0, 1.4, "limit on |φd|, |θd| [rad]; 0 = off"),
    GainField("min_vert_acc", 1, 0.0, 100.0, "floor on μz + g [m/s²]", lo_open=True),
    GainField("exact_mixer", 0, 0, 0, "large-angle inverse map (asin) instead of Remark 1"),
    GainField("combined_tilt", 0, 0, 0, "also limit √(δcx² + δcy²) ≤ δ_max"),
    GainField("bumpless_tau", 1, 0.0, 100.0, "decay of the gain-change offset [s]",
              lo_open=True),
)


class Controller(ABC):
    """Base class; subclasses implement `_reset`, `_control`, `_commit`, `_apply_gains`."""

    name: ClassVar[str] = "base"
    schema: ClassVar[tuple[GainField, ...]] = COMMON_GAINS
    #: flies an `AttitudeTarget` (`update_attitude`): its structure has an inner attitude loop
    attitude_capable: ClassVar[bool] = False

    def __init__(self, airframe: AirframeModel,
                 gains: str | Path | Mapping[str, Any] | None = None) -> None:
        self.airframe = airframe
        self._gains: dict[str, GainValue] = load_gains(self.name, self.schema, gains)
        self.internals = ControllerInternals()
        # time of the last tick and whether there was one (a float and a flag rather than
        # `float | None`: compiled, an optional float is a boxed object, one allocation a tick)
        self._t_last = 0.0
        self._ticked = False
        self._bump = (0.0, 0.0, 0.0, 0.0)
        self._bump_on = False
        # the last tick's inputs (for `_dry_run`; not optional for the same reason)
        self._last_in: tuple[Vec3, Vec3, Vec3, Vec3, Reference] = (
            ZERO3, ZERO3, ZERO3, ZERO3, Reference())
        self._have_last_in = False
        self._last_att: AttitudeTarget | None = None  # the last tick's attitude target, if any
        self._att_on = False  # the last tick flew an attitude target (not a reference)
        self._holding = False
        self._reset_done = False
        # `internals.saturation` was last filled from this mask (skip rewriting equal flags)
        self._flags_mask = -1
        self._flags_obj: object = None
        self._dt = 0.0  # dt of the tick `update` computed, for `commit`
        self._apply_common(self._gains)
        self._apply_gains(self._gains, None)

    # ----------------------------------------------------------------------------- gains
    @property
    def gains(self) -> dict[str, GainValue]:
        """A copy of the current (validated) gains."""
        return dict(self._gains)

    def _apply_common(self, g: Mapping[str, GainValue]) -> None:
        self._dt_nominal = scalar(g, "dt_nominal")
        self._dt_max = scalar(g, "dt_max")
        self._tilt_max = scalar(g, "tilt_max")
        self._min_vert = scalar(g, "min_vert_acc")
        self._bump_tau = scalar(g, "bumpless_tau")
        # the mixer stage's settings live in the controller's gains (CTL_EXACT_MIX, CTL_COMB_TILT)
        self.mixer_settings = MixerSettings(bool(g["exact_mixer"]), bool(g["combined_tilt"]))

    def set_gains(self, changes: Mapping[str, Any], bumpless: bool = True) -> None:
        """Validate and apply a subset of gains; `bumpless` hides the jump (see module doc)."""
        new = parse_gains(self.schema, changes, "<set_gains>", base=self._gains)
        old_u = self._dry_run()
        old = self._gains
        self._gains = new
        self._apply_common(new)
        self._apply_gains(new, old)
        new_u = self._dry_run()
        if bumpless and old_u is not None and new_u is not None:
            b = self._bump
            self._bump = (b[0] + old_u[0] - new_u[0], b[1] + old_u[1] - new_u[1],
                          b[2] + old_u[2] - new_u[2], b[3] + old_u[3] - new_u[3])
            self._bump_on = True
        log.info("%s: gains changed: %s", self.name, sorted(changes))

    def handover(self, previous: Controller, t: float, measurement: Any,
                 reference: Reference) -> None:
        """Take over from `previous` (a controller switch in flight) without a jump.

        Reset from the measurement, then start with the offset `previous`'s last wrench minus
        this controller's first wrench, decaying over `bumpless_tau` like a gain change.
        """
        self.reset(t, measurement)
        m = measurement
        self._last_in = (m.pos, m.vel, m.euler, m.rates, reference)
        self._have_last_in = True
        new_u = self._dry_run()
        it = previous.internals
        old_u = (it.thrust, *it.torque)
        if new_u is not None and it.thrust > 0.0 and math.isfinite(sum(old_u)):
            self._bump = (old_u[0] - new_u[0], old_u[1] - new_u[1], old_u[2] - new_u[2],
                          old_u[3] - new_u[3])
            self._bump_on = True
        log.info("%s: took over from %s at t=%.3f s", self.name, previous.name, t)

    def _dry_run(self) -> tuple[float, float, float, float] | None:
        if not self._have_last_in:
            return None
        pos, vel, eta, rates, ref = self._last_in
        att = self._last_att
        u = (self._control(0.0, pos, vel, eta, rates, ref) if att is None
             else self._control_attitude(0.0, pos, vel, eta, rates, att))
        return u if math.isfinite(u[0] + u[1] + u[2] + u[3]) else None

    # ----------------------------------------------------------------------------- ticks
    def reset(self, t: float, measurement: Any) -> None:
        """Initialise states from the measurement (observers: x̂(0) = x(0), I(0) = 0)."""
        m = measurement
        chk = t + sum(m.pos) + sum(m.vel) + sum(m.euler) + sum(m.rates)
        if not math.isfinite(chk):
            raise ValueError("reset() needs a finite measurement and t")
        self._ticked = False
        self._bump = (0.0, 0.0, 0.0, 0.0)
        self._bump_on = False
        self._holding = False
        self._have_last_in = False
        self._att_on = False
        self._last_att = None
        self.internals = ControllerInternals()
        self._reset(t, m.pos, m.vel, m.euler, m.rates)
        self._reset_done = True

    def update(self, t: float, measurement: Any, reference: Reference) -> Wrench | None:
        """One control tick: the wrench wanted at time t, or None to hold (non-finite input)."""
        m = measurement
        r = reference
        # typed once here (Any otherwise: every sum below would be a boxed Python operation);
        # a `Measurement` is read natively, any other object with its fields by name
        pos: Vec3
        vel: Vec3
        eta: Vec3
        rates: Vec3
        if isinstance(m, Measurement):
            pos, vel, eta, rates = m.pos, m.vel, m.euler, m.rates
        else:
            pos, vel, eta, rates = m.pos, m.vel, m.euler, m.rates
        rp, rv, ra = r.pos, r.vel, r.acc
        chk = (t + pos[0] + pos[1] + pos[2] + vel[0] + vel[1] + vel[2] + eta[0] + eta[1]
               + eta[2] + rates[0] + rates[1] + rates[2] + rp[0] + rp[1] + rp[2] + rv[0]
               + rv[1] + rv[2] + ra[0] + ra[1] + ra[2] + r.yaw + r.yaw_rate + r.yaw_acc)
        if chk - chk != 0.0:  # NaN or ±inf somewhere (inf − inf = NaN)
            self._hold(t, "non-finite measurement or reference")
            return None
        if not self._reset_done:
            self.reset(t, m)
        dt = self._tick_dt(t)
        u0, u1, u2, u3 = self._control(dt, pos, vel, eta, rates, r)
        self._att_on = False  # (a switch back takes no offset: docs/controller.md#the-attitude-path)
        self._last_att = None
        return self._finish(t, dt, u0, u1, u2, u3, pos, vel, eta, rates, r)

    def update_attitude(self, t: float, measurement: Any, target: AttitudeTarget) -> Wrench | None:
        """One tick on an attitude target (the inner loop only; `AttitudeTarget`): the wrench
        wanted, or None to hold (non-finite input, or a controller without an attitude path)."""
        m = measurement
        pos: Vec3
        vel: Vec3
        eta: Vec3
        rates: Vec3
        if isinstance(m, Measurement):
            pos, vel, eta, rates = m.pos, m.vel, m.euler, m.rates
        else:
            pos, vel, eta, rates = m.pos, m.vel, m.euler, m.rates
        e, w = target.euler, target.rates
        chk = (t + pos[0] + pos[1] + pos[2] + vel[0] + vel[1] + vel[2] + eta[0] + eta[1]
               + eta[2] + rates[0] + rates[1] + rates[2] + e[0] + e[1] + e[2] + w[0] + w[1]
               + w[2] + target.thrust)
        if chk - chk != 0.0:
            self._hold(t, "non-finite measurement or attitude target")
            return None
        if not self.attitude_capable:
            self._hold(t, "no attitude path in this controller")
            return None
        if not self._reset_done:
            self.reset(t, m)
        dt = self._tick_dt(t)
        u0, u1, u2, u3 = self._control_attitude(dt, pos, vel, eta, rates, target)
        self._att_on = True
        self._last_att = target
        return self._finish(t, dt, u0, u1, u2, u3, pos, vel, eta, rates, self._last_in[4])

    def _tick_dt(self, t: float) -> float:
        """dt of this tick (dt_nominal after a reset, clipped to [0, dt_max]); the clock moves on."""
        if not self._ticked:
            dt = self._dt_nominal
        else:
            dt = t - self._t_last
            if dt < 0.0:
                dt = 0.0
            elif dt > self._dt_max:
                dt = self._dt_max
        self._t_last = t
        self._ticked = True
        return dt

    def _finish(self, t: float, dt: float, u0: float, u1: float, u2: float, u3: float,
                pos: Vec3, vel: Vec3, eta: Vec3, rates: Vec3, r: Reference) -> Wrench | None:
        """The bumpless offset, the finite check of the command, the internals."""
        if self._bump_on:
            b = self._bump
            u0 += b[0]
            u1 += b[1]
            u2 += b[2]
            u3 += b[3]
            k = math.exp(-dt / self._bump_tau)
            self._bump = (b[0] * k, b[1] * k, b[2] * k, b[3] * k)
            if abs(self._bump[0]) + abs(self._bump[1]) + abs(self._bump[2]) + abs(
                    self._bump[3]) < 1e-12:
                self._bump_on = False
        chk = u0 + u1 + u2 + u3
        if chk - chk != 0.0:  # not finite (math.isfinite would be a Python call when compiled)
            self._hold(t, "non-finite computed command")
            return None
        self._dt = dt
        it = self.internals
        it.thrust = u0
        it.torque = (u1, u2, u3)
        it.held_last_command = False
        if self._holding:
            self._holding = False
            log.info("%s: finite input again at t=%.6f; control resumed", self.name, t)
        self._last_in = (pos, vel, eta, rates, r)
        self._have_last_in = True
        return Wrench(u0, u1, u2, u3)

    def commit(self, mix: MixResult) -> None:
        """Advance the states over the tick `update` computed, with what the mixer achieved."""
        mask = mix.mask
        self._commit(self._dt, mix.thrust, mix.tau_phi, mix.tau_theta, mix.tau_psi, mask)
        it = self.internals
        it.thrust_achieved = mix.thrust
        it.torque_achieved = (mix.tau_phi, mix.tau_theta, mix.tau_psi)
        sat = it.saturation
        if mask != self._flags_mask or sat is not self._flags_obj:  # flags as of this mask
            flags_from_mask(mask, sat)
            self._flags_mask = mask
            self._flags_obj = sat

    def _hold(self, t: float, why: str) -> None:
        if not self._holding:
            log.warning("%s: %s at t=%r; holding the last safe command", self.name, why, t)
            self._holding = True
        if math.isfinite(t):
            if self._ticked:
                self._t_last = t
        self.internals.held_last_command = True
        return None

    # ----------------------------------------------------------------------------- hooks
    @abstractmethod
    def _apply_gains(self, new: Mapping[str, GainValue],
                     old: Mapping[str, GainValue] | None) -> None:
        """Take the gains into the working attributes (old is None at construction)."""

    @abstractmethod
    def _reset(self, t: float, pos: Vec3, vel: Vec3, eta: Vec3, rates: Vec3) -> None:
        """Initialise the controller states."""

    @abstractmethod
    def _control(self, dt: float, pos: Vec3, vel: Vec3, eta: Vec3, rates: Vec3,
                 ref: Reference) -> tuple[float, float, float, float]:
        """(Tz, τφ, τθ, τψ) requested; must not change persistent state (scratch only)."""

    def _control_attitude(self, dt: float, pos: Vec3, vel: Vec3, eta: Vec3, rates: Vec3,
                          target: AttitudeTarget) -> tuple[float, float, float, float]:
        """(Tz, τφ, τθ, τψ) for an attitude target (controllers with `attitude_capable`)."""
        raise NotImplementedError(f"{self.name}: no attitude path")

    @abstractmethod
    def _commit(self, dt: float, tz_a: float, tx_a: float, ty_a: float, tp_a: float,
                mask: int) -> None:
        """Advance the states by dt with the achieved thrust and torque; fill internals."""
