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

from . import ftdo_kernel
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

    def __init__(self, controllers: Sequence[Controller], backend: str = "numpy") -> None:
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
        if backend not in ("numpy", "numba"):
            raise ValueError(f"backend must be 'numpy' or 'numba', got {backend!r}")
        if backend == "numba" and not (ftdo_kernel.AVAILABLE and self.name == "ftdo"):
            raise ValueError("backend 'numba' is the ftdo controller's, with numba installed (docs/batch.md)")
        self.backend = backend
        if backend == "numba":
            self._kg, self._ks, self._ko = _ftdo_arrays(ctls, self.mixer)
        self._ticked = False
        self._t_last = 0.0
        self.held = np.zeros(n, dtype=bool)
        self.last: BatchMix | None = None
        #: worlds whose next tick is their first (set by `coaxbatch.splice.restart`); None: none
        self.restarted: NDArray[np.bool_] | None = None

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
        pend = self.restarted
        if pend is not None:  # worlds replaced in the batch (`coaxbatch.splice`): their first tick
            old = law.states()
            law.reset(pos, vel, eta, rates)
            law.restore(old, ~pend)
            if isinstance(law, BatchBackstepping):
                law._need_filter_init = pend  # noqa: SLF001 - the law's own per-world flag
            dt = np.where(pend, self.dt_nominal, dt)
            self.restarted = None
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

    def tick_state(self, t: float, x: F64, ref: Reference) -> BatchMix:
        """`tick` from the plant's (13, N) state and one reference common to every world; with
        backend 'numba' one compiled loop (`ftdo_kernel.ftdo_tick`) does the whole tick."""
        if self.backend != "numba":
            eta = _euler(x)
            return self.tick(t, x[0:3], x[3:6], eta, x[10:13], BatchReference.of(ref))
        if not self._ticked:
            dt = self.dt_nominal
        else:
            dt = np.minimum(max(t - self._t_last, 0.0), self.dt_max)
        init = not self._ticked
        self._t_last = t
        self._ticked = True
        r = np.array([*ref.pos, *ref.vel, *ref.acc, ref.yaw, ref.yaw_rate, ref.yaw_acc])
        ftdo_kernel.ftdo_tick(x, r, self._kg, self._ks, self._ko, self.held, np.ascontiguousarray(dt), init)
        o = self._ko
        mix = BatchMix(o[0].copy(), o[1].copy(), o[2].copy(), o[3].copy(), o[4].copy(), o[5].copy(),
                       o[6].copy(), o[7].copy(), o[14].astype(np.int64))
        self.theta1, self.theta2 = o[8:11].copy(), o[11:14].copy()
        self.last = mix
        return mix


def _euler(x: F64) -> F64:
    """(3, N) η of the (13, N) state (`BatchPlant.euler`)."""
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    sinp = np.clip(2.0 * (qw * qy - qz * qx), -1.0, 1.0)
    return np.array([np.arctan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy)), np.arcsin(sinp),
                     np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))])


def _ftdo_arrays(ctls: list[Controller], mx: BatchMixer) -> tuple[F64, F64, F64]:
    """The gains (NG, N), states (NS, N) and outputs (NO, N) of `ftdo_kernel`."""
    rows: list[Any] = []
    gs = [c.gains for c in ctls]
    for k in ("K1", "K2", "K3", "K4"):
        rows += list(np.array([g[k] for g in gs], dtype=np.float64).T)
    obs = [(c.obs_t, c.obs_r) for c in ctls if isinstance(c, BacksteppingController)]
    for which, attr in ((0, "_la"), (0, "_lb"), (1, "_la"), (1, "_lb")):
        rows += list(np.array([getattr(o[which], attr) for o in obs], dtype=np.float64).T)
    rows += [np.array([o[0].sigma1 for o in obs]), np.array([o[0].sigma2 for o in obs])]  # type: ignore[attr-defined]
    law = [c for c in ctls if isinstance(c, BacksteppingController)]
    rows += [np.array([c.filter.wn for c in law]), np.array([c.filter.zeta for c in law])]
    rows += [np.array([float(g["tilt_max"]) for g in gs]), np.array([float(g["min_vert_acc"]) for g in gs])]
    af = [c.airframe for c in ctls]
    rows += [np.array([a.mass for a in af]), np.array([a.g for a in af]), np.array([a.J[0] for a in af]),
             np.array([a.J[1] for a in af]), np.array([a.J[2] for a in af])]
    rows += [mx.ka, mx.kb, mx.g1, mx.g2, mx.d, mx.w2min, mx.w2max, mx.dmax, mx.combined.astype(np.float64)]
    kg = np.ascontiguousarray(np.array(rows, dtype=np.float64))
    assert kg.shape[0] == ftdo_kernel.NG
    n = len(ctls)
    return kg, np.zeros((ftdo_kernel.NS, n)), np.zeros((ftdo_kernel.NO, n))


def _fields(m: BatchMix) -> tuple[Any, ...]:
    return (m.omega1, m.omega2, m.delta_cx, m.delta_cy, m.thrust, m.tau_phi, m.tau_theta,
            m.tau_psi, m.mask)
