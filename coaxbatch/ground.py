"""Ground contact of the batched plant (docs/batch.md#ground-contact): the scalar simulator's
contact physics (`vehicle_sim.ground_contact`, docs/model.md#ground-contact-ours) for every world
whose ground is on.

Two forms, one per plant backend:

- numpy: the scalar `GroundContact` object of each world (built by that world's `Simulator`) is
  stepped itself, on that world's floats, for the few worlds whose ground matters this step
  (asleep, in contact, or within reach of the ground); the others keep the batched RK4. The same
  code as the scalar, so the same equations by construction.
- numba: the same state as arrays (`ContactArrays`, read from the scalar objects at the start)
  stepped inside the compiled plant step by `contact_kernel.contact_world`, the port of the
  scalar methods (why a port: contact_kernel's docstring).

Both apply `Simulator._advance`'s branches in its order: asleep with every input as in the last
step (the state held), clear of the ground (the plain RK4), else `Simulator._contact_step`
(wake, hold, leave, or the contact-aware RK4 with crashes and sleep).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehicle_sim.ground_contact import GroundContact, applied_force
from vehicle_sim.rigid_body import RigidBody
from vehicle_sim.simulator import Simulator

from . import contact_kernel as ck

F64 = NDArray[np.float64]
Vec3 = tuple[float, float, float]


@dataclass
class ContactArrays:
    """The contact state of N worlds as the compiled step holds it (contact_kernel's docstring)."""

    pb: F64
    npt: NDArray[np.int64]
    gp: F64
    pa: F64
    pf: NDArray[np.int8]
    cf: F64
    ci: NDArray[np.int64]

    @classmethod
    def of(cls, gcs: Sequence[GroundContact | None], h: float) -> ContactArrays:
        """From the scalar objects (their state now: a world resting on the ground starts asleep)."""
        n = len(gcs)
        p = max([g.n for g in gcs if g is not None] or [1])
        a = cls(np.zeros((3, p, n)), np.zeros(n, dtype=np.int64), np.zeros((ck.GP_ROWS, n)),
                np.zeros((4, p, n)), np.zeros((2, p, n), dtype=np.int8), np.zeros((ck.CF_ROWS, n)),
                np.zeros((ck.CI_ROWS, n), dtype=np.int64))
        a.gp[ck.ZCLEAR] = math.inf
        for i, g in enumerate(gcs):
            if g is None:
                continue
            a.npt[i] = g.n
            a.pb[0, :g.n, i], a.pb[1, :g.n, i], a.pb[2, :g.n, i] = g.bx, g.by, g.bz
            a.gp[:, i] = (g.k, g.c, g.kt, g.ct, g.mu_s, g.mu_k, g.v_slip, g.crash_speed, g.cos_tilt,
                          g.ground.z0, g.z_clear, g.nsub, g.sleep_steps, 1.0)
            a.pa[0, :g.n, i], a.pa[1, :g.n, i], a.pa[2, :g.n, i], a.pa[3, :g.n, i] = g.ax, g.ay, g.sdx, g.sdy
            a.pf[0, :g.n, i], a.pf[1, :g.n, i] = g.touch, g.slide
            a.cf[:ck.CRASH_T, i] = (*g.force, *g.torque, *g.sleep_f, *g.sleep_l, *g.rest_wr, *g.rest_f, *g.rest_t)
            a.cf[ck.CRASH_T, i], a.cf[ck.IMPACT, i] = g.crash_t, g.impact_speed
            a.ci[:, i] = (int(g.active), int(g.asleep), g.quiet, g.touching, 0, 0, 0)
            if g.crash:
                raise ValueError(f"world {i}: has crashed already")
        return a


class BatchGround:
    """The worlds' ground contact: the scalar objects (numpy form) and their arrays (numba form)."""

    def __init__(self, sims: Sequence[Simulator], h: float) -> None:
        self.h = h
        self.gcs: list[GroundContact | None] = [s._gc for s in sims]  # noqa: SLF001 - the world's own
        self.bodies: list[RigidBody] = [s.body for s in sims]
        self.on = np.array([g is not None for g in self.gcs], dtype=bool)
        #: the height below which a contact point may reach the ground (+ 2h|υz|; inf: no ground)
        self.zc = np.array([math.inf if g is None else g.z_clear for g in self.gcs])
        #: numpy form: the worlds whose contact state is live (active or asleep)
        self.engaged = np.array([g is not None and (g.active or g.asleep) for g in self.gcs], dtype=bool)
        self.landed = np.array([s.landed for s in sims], dtype=bool)
        self.arrays = ContactArrays.of(self.gcs, h)
        self.arrays.ci[ck.LANDED] = self.landed

    # ---------------------------------------------------------------- what a sweep reads
    def crash(self, k: int, compiled: bool) -> str:
        """World k's crash reason as `Simulator.crash` words it ("" none)."""
        if not compiled:
            g = self.gcs[k]
            return "" if g is None else g.crash
        c = int(self.arrays.ci[ck.CRASH, k])
        if c == 1:
            return f"impact at {float(self.arrays.cf[ck.CRASH_SPEED, k]):.2f} m/s"
        return "tip-over" if c == 2 else ""

    def crash_t(self, k: int, compiled: bool) -> float | None:
        """When world k crashed [s] (None: it has not)."""
        if not self.crash(k, compiled):
            return None
        g = self.gcs[k]
        return float(self.arrays.cf[ck.CRASH_T, k]) if compiled or g is None else g.crash_t

    def touched(self, compiled: bool) -> NDArray[np.bool_]:
        """(N,) crashed or pushed by the ground now (the scalar env's end: `Simulator.crash`,
        `Simulator.contact_force`)."""
        if compiled:
            c = self.arrays
            return (c.ci[ck.CRASH] != 0) | (c.cf[ck.FC:ck.FC + 3] != 0.0).any(axis=0)
        return np.array([g is not None and (g.crash != "" or g.force != (0.0, 0.0, 0.0)) for g in self.gcs],
                        dtype=bool)

    def replace(self, k: int, other: BatchGround) -> None:
        """World k's contact becomes world 0 of `other` (`coaxbatch.splice`, numpy form)."""
        self.gcs[k] = other.gcs[0]
        self.bodies[k] = other.bodies[0]
        for name in ("on", "zc", "engaged", "landed"):
            getattr(self, name)[k] = getattr(other, name)[0]

    def impact_speed(self, k: int, compiled: bool) -> float:
        """`GroundContact.impact_speed` of world k (0 without a ground)."""
        g = self.gcs[k]
        if compiled:
            return float(self.arrays.cf[ck.IMPACT, k])
        return 0.0 if g is None else g.impact_speed

    def landed_now(self, compiled: bool) -> NDArray[np.bool_]:
        """(N,) in contact and at rest (`Simulator.landed`)."""
        return self.arrays.ci[ck.LANDED] != 0 if compiled else self.landed.copy()

    # ---------------------------------------------------------------- the numpy form's step
    def step_numpy(self, pl: Any, old: F64, new: F64, wr0: tuple[F64, ...], wrh: tuple[F64, ...],
                   wr1: tuple[F64, ...], t_end: F64 | float) -> None:
        """Replace column k of `new` (the batched plain RK4 of `old`) by the scalar contact step
        for each world whose ground matters; t_end: the time at the step end (per world or one)."""
        h = self.h
        near = self.on & ~pl.terminated & (self.engaged | ~(old[2] - self.zc > 2.0 * h * np.abs(old[5])))
        if not near.any():
            return
        gn_all = pl.gnorm
        for k in np.flatnonzero(near).tolist():
            g = self.gcs[k]
            assert g is not None
            s = tuple(old[:, k].tolist())
            w0 = (float(wr0[0][k]), float(wr0[1][k]), float(wr0[2][k]), float(wr0[3][k]),
                  float(wr0[4][k]), float(wr0[5][k]))
            wh = (float(wrh[0][k]), float(wrh[1][k]), float(wrh[2][k]), float(wrh[3][k]),
                  float(wrh[4][k]), float(wrh[5][k]))
            w1 = (float(wr1[0][k]), float(wr1[1][k]), float(wr1[2][k]), float(wr1[3][k]),
                  float(wr1[4][k]), float(wr1[5][k]))
            fe: Vec3 = (float(pl.fext[0, k]), float(pl.fext[1, k]), float(pl.fext[2, k]))
            te: Vec3 = (float(pl.text[0, k]), float(pl.text[1, k]), float(pl.text[2, k]))
            air: Vec3 = (float(pl.air[0, k]), float(pl.air[1, k]), float(pl.air[2, k]))
            gn: Vec3 | None = None
            if gn_all is not None:
                gn = (float(gn_all[0, k]), float(gn_all[1, k]), float(gn_all[2, k]))
            gn_on = gn is not None and (gn[0] != 0.0 or gn[1] != 0.0 or gn[2] != 0.0)
            cd = float(pl.c_drag[k]) if pl.dist.has_air else 0.0
            t = float(t_end if isinstance(t_end, float) else t_end[k])
            vz = s[5]
            if g.asleep and w1 == g.rest_wr and fe == g.rest_f and te == g.rest_t and not gn_on:
                res = s  # asleep and every input as in the last step: the same state
            elif not g.active and s[2] - self.zc[k] > 2.0 * h * (vz if vz > 0.0 else -vz):
                continue  # clear of the ground: the batched RK4 stands
            else:
                res = self._contact_step(k, g, s, w0, wh, w1, fe, te, air, cd, gn, gn_on, t)
            new[:, k] = res
            self.engaged[k] = g.active or g.asleep

    def _contact_step(self, k: int, g: GroundContact, s: tuple[float, ...], w0: Any, wh: Any,
                      w1: Any, fe: Vec3, te: Vec3, air: Vec3, cd: float, gn: Vec3 | None,
                      gn_on: bool, t: float) -> tuple[float, ...]:
        """`Simulator._contact_step` on world k's scalar `GroundContact` (the crash is logged
        by the caller's metrics, not here)."""
        h = self.h
        if g.asleep and gn_on:
            g.wake()
        if g.asleep:
            fa = applied_force(s, w1, fe, air, cd)  # type: ignore[arg-type]
            if not g.wakes(fa, (w1[3] + te[0], w1[4] + te[1], w1[5] + te[2])):
                g.hold(fa)
                g.rest_wr, g.rest_f, g.rest_t = w1, fe, te
                if cd != 0.0:
                    g.rest_f = (math.nan, 0.0, 0.0)
                return s
        if g.clear(s, h):  # type: ignore[arg-type]
            g.leave()
            self.landed[k] = False
            return self.bodies[k].rk4(s, h, w0, wh, w1, fe, te, air, cd, gn)  # type: ignore[arg-type]
        out = g.step(s, h, w0, wh, w1, fe, te, air, cd, gn, gn_on, t)  # type: ignore[arg-type]
        self.landed[k] = g.at_rest(out)
        return out
