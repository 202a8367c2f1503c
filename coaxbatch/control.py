"""One control tick of N worlds: `autopilot.control.chain.control_tick` (controller → mixer →
controller with the achieved wrench) with the timing and non-finite guard of
`autopilot.control.base.Controller`, on arrays.

Built from N scalar controllers of one type (`make_controller(name, airframe, gains)`: their
validated gains and nominal airframes become the arrays), so a sweep varies a world's gains or
airframe exactly as it varies the scalar controller's.

Not batched: `set_gains` / `handover` in flight (the bumpless offset), the exact mixer.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from autopilot.control.backstepping import BacksteppingController
from autopilot.control.base import Controller
from autopilot.control.pid import PidController
from autopilot.control.types import Reference

from .backstepping import BatchBackstepping
from .mixer import BatchMix, BatchMixer
from .pid import BatchPid

F64 = NDArray[np.float64]


@dataclass
class BatchReference:
    """ξd, ξ̇d, ξ̈d (3 rows: a float each, common, or an array of N) and ψd, ψ̇d, ψ̈d."""

    pos: Any = (0.0, 0.0, 0.0)
    vel: Any = (0.0, 0.0, 0.0)
    acc: Any = (0.0, 0.0, 0.0)
    yaw: Any = 0.0
    yaw_rate: Any = 0.0
    yaw_acc: Any = 0.0

    @classmethod
    def of(cls, r: Reference) -> BatchReference:
        """The same scalar reference for every world."""
        return cls(r.pos, r.vel, r.acc, r.yaw, r.yaw_rate, r.yaw_acc)

    def _parts(self) -> list[Any]:
        return [*self.pos, *self.vel, *self.acc, self.yaw, self.yaw_rate, self.yaw_acc]


class BatchController:
    """N controllers of one type with their mixers; `tick(t, pos, vel, eta, rates, ref)`.

    A world whose input or computed wrench is not finite holds: its states stay, its last
    command is returned again and `held[k]` is set (the scalar's `update` → None).
    """

    def __init__(self, controllers: Sequence[Controller]) -> None:
        ctls = list(controllers)
        if not ctls:
            raise ValueError("a batch needs at least one controller")
        names = {c.name for c in ctls}
        if len(names) != 1:
            raise ValueError(f"the worlds' controllers differ: {sorted(names)}")
        self.name = ctls[0].name
        self.n = n = len(ctls)
        gs = [c.gains for c in ctls]
        if any(bool(g["exact_mixer"]) for g in gs):
            raise ValueError("exact_mixer is not batched (docs/batch.md)")
        self.dt_nominal = np.array([float(g["dt_nominal"]) for g in gs])
        self.dt_max = np.array([float(g["dt_max"]) for g in gs])
        if all(isinstance(c, BacksteppingController) for c in ctls):
            self.law: BatchBackstepping | BatchPid = BatchBackstepping(
                [c for c in ctls if isinstance(c, BacksteppingController)])
        elif all(isinstance(c, PidController) for c in ctls):
            self.law = BatchPid([c for c in ctls if isinstance(c, PidController)])
        else:
            raise ValueError(f"controller {self.name!r} is not batched")
        self.mixer = BatchMixer([c.airframe for c in ctls], [bool(g["combined_tilt"]) for g in gs])
        self._ticked = False
        self._t_last = 0.0
        self.held = np.zeros(n, dtype=bool)
        self.last: BatchMix | None = None

    def tick(self, t: float, pos: F64, vel: F64, eta: F64, rates: F64, ref: BatchReference) -> BatchMix:
        """The mixer's result for every world at time t (inputs (3, N) arrays)."""
        law = self.law
        chk = t + pos.sum(axis=0) + vel.sum(axis=0) + eta.sum(axis=0) + rates.sum(axis=0)
        for v in ref._parts():
            chk = chk + v
        if not self._ticked:
            law.reset(pos, vel, eta, rates)
            dt = self.dt_nominal
        else:
            dt = np.minimum(max(t - self._t_last, 0.0), self.dt_max)
        self._t_last = t
        self._ticked = True
        old = law.states()
        u = law.control(dt, pos, vel, eta, rates, ref)
        chk = chk + (u[0] + u[1] + u[2] + u[3])
        hold = ~np.isfinite(chk)
        mix = self.mixer.mix(*u)
        law.commit(dt, mix.thrust, mix.tau_phi, mix.tau_theta, mix.tau_psi, mix.mask)
        self.held = hold
        if hold.any():
            law.restore(old, hold)
            prev = self.last
            if prev is not None:
                mix = BatchMix(*(np.where(hold, a, b) for a, b in zip(
                    _fields(prev), _fields(mix), strict=True)))
        self.last = mix
        return mix


def _fields(m: BatchMix) -> tuple[Any, ...]:
    return (m.omega1, m.omega2, m.delta_cx, m.delta_cy, m.thrust, m.tau_phi, m.tau_theta,
            m.tau_psi, m.mask)
