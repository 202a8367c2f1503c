"""The simulator's plant for N worlds at once: `vehicle_sim.simulator.Simulator._advance`
(actuators → rotor wrench → disturbances → rigid-body RK4 → ground contact → battery) on numpy
arrays.

Layout (docs/batch.md#layout): the state is held as (13, N), one contiguous row per state
variable (ξ, υ, q, Ω_b in `vehicle_sim.rigid_body`'s order), because every operation of the step
works on one variable of all worlds; `state` gives the (N, 13) view. Parameters that differ
between worlds (mass, inertia, rotor coefficients, actuator limits, drag, battery, disturbances)
are arrays of N; the physics step h is common (the worlds step in lockstep).

Equality with the scalar core: each expression below is the scalar module's expression with
arrays for floats, in the same operation order (IEEE float64 operations give the same result
elementwise; numpy's sin/cos/exp/asin/atan2/pow equal `math`'s on the build this was measured
on, docs/batch.md#equality), and branches become `np.where` on both sides' values.

Ground contact (`vehicle_sim.ground_contact`) as the scalar has it, for every world with `ground`
on: `coaxbatch.ground` (the numpy form steps each world's scalar `GroundContact` itself, the
numba form its port inside the compiled step). A world with a non-finite state is flagged in
`terminated` and frozen. Not batched: sensors (the measurement is the true state, as the
scalar's ideal, undelayed state sensor delivers it), failures, runtime injection.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehicle_sim.disturbances import parse_disturbances
from vehicle_sim.simulator import Simulator

from . import kernel
from .disturbances import BatchDisturbances
from .ground import BatchGround

F64 = NDArray[np.float64]


def _col(vals: Sequence[float]) -> F64:
    return np.array(vals, dtype=np.float64)


class BatchPlant:
    """N worlds of the coaxial vehicle; `step(w1, w2, dcx, dcy)` advances all by h.

    Built from N scenario configurations (dicts, `SimConfig`s or YAML paths, what `Simulator`
    takes): each is loaded and validated by the scalar `Simulator`, whose initial state,
    actuator state and parameters become column k of the arrays.
    """

    def __init__(self, configs: Sequence[Any], backend: str = "numpy") -> None:
        if backend not in ("numpy", "numba"):
            raise ValueError(f"backend must be 'numpy' or 'numba', got {backend!r}")
        if backend == "numba" and not kernel.AVAILABLE:
            raise ValueError("backend 'numba' needs numba (pip install 'coaxpilot[batch]')")
        self.backend = backend
        sims = [Simulator(c) for c in configs]
        if not sims:
            raise ValueError("a batch needs at least one world")
        dts = {s.dt for s in sims}
        if len(dts) != 1:
            raise ValueError(f"every world needs the same physics step, got {sorted(dts)}")
        for k, s in enumerate(sims):
            if s._fail_on:  # noqa: SLF001 - a read of the scalar's own flag
                raise ValueError(f"world {k}: failures are not batched")
        self.n = n = len(sims)
        self.h: float = sims[0].dt
        self.k = 0
        self.t = 0.0
        #: per-world first step of the world's episode (`coaxbatch.splice`); None: all at step 0
        self.k0: NDArray[np.int64] | None = None
        self.seeds = [s.cfg.seed for s in sims]
        # body
        self.m = _col([s.mass for s in sims])
        self.g = _col([s.g for s in sims])
        self.jx = _col([s.J[0] for s in sims])
        self.jy = _col([s.J[1] for s in sims])
        self.jz = _col([s.J[2] for s in sims])
        # rotor (eqs. 2–3)
        self.ka = _col([s.rotor.kappa_alpha for s in sims])
        self.kb = _col([s.rotor.kappa_beta for s in sims])
        self.d = _col([s.rotor.d for s in sims])
        self.gam1 = _col([s.rotor.gamma1 for s in sims])
        self.gam2 = _col([s.rotor.gamma2 for s in sims])
        self.sg = _col([float(s.rotor.sigma_sign) for s in sims])
        # actuators (limits; exact lag factors as the scalar computes them, with math.exp)
        lim = [s.limits for s in sims]
        self.wmin = _col([a.omega_min for a in lim])
        self.wmax = _col([a.omega_max for a in lim])
        self.dmax = _col([a.delta_max for a in lim])
        self.stau = _col([a.servo_tau for a in lim])
        self.srate = _col([a.servo_rate_max for a in lim])
        h = self.h
        self.em_h = _col([math.exp(-0.5 * h / a.motor_tau) for a in lim])
        self.em_1 = _col([math.exp(-h / a.motor_tau) for a in lim])
        self.es_h = _col([math.exp(-0.5 * h / a.servo_tau) for a in lim])
        self.es_1 = _col([math.exp(-h / a.servo_tau) for a in lim])
        acts = [s.act for s in sims]
        self.aw1 = _col([a.w1 for a in acts])  # actual Ω1, Ω2, δcx, δcy now
        self.aw2 = _col([a.w2 for a in acts])
        self.adx = _col([a.dx for a in acts])
        self.ady = _col([a.dy for a in acts])
        self.cw1, self.cw2 = self.aw1.copy(), self.aw2.copy()  # held commands after limits
        self.cdx, self.cdy = self.adx.copy(), self.ady.copy()
        self.hw1, self.hw2 = self.aw1.copy(), self.aw2.copy()  # mid-step outputs
        self.hdx, self.hdy = self.adx.copy(), self.ady.copy()
        # state (13, N)
        self.x: F64 = np.array([s.s for s in sims], dtype=np.float64).T.copy()
        self.ground = np.array([s.ground for s in sims], dtype=bool)
        # the contact state of each world (its scalar GroundContact and, for numba, its arrays)
        self.gnd = BatchGround(sims, self.h)
        #: the scalar's contact test (`Simulator._advance`): below zc + 2h|υz| a contact point may
        #: reach the ground and the contact physics runs (inf: no ground)
        self.zc = self.gnd.zc
        self.terminated = np.zeros(n, dtype=bool)
        # disturbances, parsed again per world with fresh streams (as `Simulator.reset` does)
        scheds = [parse_disturbances(s.cfg.disturbances_node, s.mass, s.cfg.seed, s.dt) for s in sims]
        self.dist = BatchDisturbances(scheds, [s.cfg.disturbances_node for s in sims], self.seeds)
        self._has_dist = len(self.dist.elements) > 0
        self.c_drag = _col([s.cfg.drag_coeff if self.dist.has_air else 0.0 for s in sims])
        self.fext: F64 = np.zeros((3, n))
        self.text: F64 = np.zeros((3, n))
        self.air: F64 = np.zeros((3, n))
        self.gnorm: F64 | None = None
        if self._has_dist:
            self._eval_disturbance(0.0)
        self.wr_end = self.wrench(self.aw1, self.aw2, self.adx, self.ady)
        # battery (`vehicle_sim.battery.Battery`)
        bats = [s.battery for s in sims]
        cfgs = [b.cfg for b in bats]
        self.cap_as = _col([c.capacity_mah * 3.6 for c in cfgs])
        self.ocv0 = _col([c.cells * c.v_empty for c in cfgs])
        self.docv = _col([c.cells * (c.v_full - c.v_empty) for c in cfgs])
        self.inv_eff = _col([1.0 / c.efficiency for c in cfgs])
        self.p_av = _col([c.p_avionics for c in cfgs])
        self.r_int = _col([c.r_int for c in cfgs])
        self.charge = _col([b.charge for b in bats])
        self.consumed_mah = np.zeros(n)
        self.consumed_wh = np.zeros(n)
        self.power = np.zeros(n)
        self.current = np.zeros(n)
        self.voltage = _col([b.voltage for b in bats])
        # the compiled step's constant rows (`kernel._step`'s par)
        self._par = np.array([self.m, self.g, self.jx, self.jy, self.jz, self.ka, self.kb, self.d,
                              self.gam1, self.gam2, self.sg, self.srate, self.c_drag, self.cap_as,
                              self.ocv0, self.docv, self.inv_eff])

    # ---------------------------------------------------------------- views
    @property
    def landed(self) -> NDArray[np.bool_]:
        """(N,) in contact with the ground and at rest (`Simulator.landed`)."""
        return self.gnd.landed_now(self.backend == "numba")

    def touched(self) -> NDArray[np.bool_]:
        """(N,) crashed or in contact with the ground now (`Simulator.crash`, `contact_force`)."""
        return self.gnd.touched(self.backend == "numba")

    def impact_speed(self, k: int) -> float:
        """World k's fastest touchdown so far [m/s] (downwards positive; 0: never touched)."""
        return self.gnd.impact_speed(k, self.backend == "numba")

    def crash(self, k: int) -> str:
        """World k's crash as `Simulator.crash` words it: an impact or a tip-over ("" none)."""
        return self.gnd.crash(k, self.backend == "numba")

    def crash_t(self, k: int) -> float | None:
        """When world k crashed [s] (`Simulator.crash_t`; None: it has not)."""
        return self.gnd.crash_t(k, self.backend == "numba")

    @property
    def state(self) -> F64:
        """(N, 13): world k's (ξ, υ, q, Ω_b) in row k (a view of the (13, N) arrays)."""
        return self.x.T

    def euler(self) -> F64:
        """(3, N) η = (φ, θ, ψ) ZYX of each world's quaternion (`StateSensor.push_state`'s form)."""
        qw, qx, qy, qz = self.x[6], self.x[7], self.x[8], self.x[9]
        sinp = np.clip(2.0 * (qw * qy - qz * qx), -1.0, 1.0)
        return np.array([
            np.arctan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy)),
            np.arcsin(sinp),
            np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)),
        ])

    # ---------------------------------------------------------------- actuators
    def command(self, w1: Any, w2: Any, dcx: Any, dcy: Any, armed: Any = True) -> None:
        """Hold a physical command (Ω [rad/s], δ [rad]; arrays of N or scalars), with the limits
        and the disarmed rule of `Actuators.command`; non-finite commands raise ValueError."""
        w1, w2, dcx, dcy = (np.broadcast_to(np.asarray(v, dtype=np.float64), (self.n,)) for v in (w1, w2, dcx, dcy))
        if not np.isfinite(w1 + w2 + dcx + dcy).all():
            bad = np.flatnonzero(~np.isfinite(w1 + w2 + dcx + dcy))
            raise ValueError(f"non-finite actuator command in worlds {bad.tolist()[:10]}")
        arm = np.broadcast_to(np.asarray(armed, dtype=bool), (self.n,))
        lo, hi, dm = self.wmin, self.wmax, self.dmax
        self.cw1 = np.where(arm, np.clip(w1, lo, hi), 0.0)
        self.cw2 = np.where(arm, np.clip(w2, lo, hi), 0.0)
        self.cdx = np.where(arm, np.clip(dcx, -dm, dm), 0.0)
        self.cdy = np.where(arm, np.clip(dcy, -dm, dm), 0.0)

    def _servo(self, d0: F64, dc: F64, s: float, e_s: F64) -> F64:
        """`actuators._servo_at` per world: lag inside the band, else rate limit then lag."""
        tau, r = self.stau, self.srate
        e0 = dc - d0
        band = r * tau
        lag = dc - e0 * e_s
        sgn = np.where(e0 > 0.0, 1.0, -1.0)
        t_sw = (np.abs(e0) - band) / r
        lin = d0 + sgn * r * s
        tail = dc - sgn * band * np.exp(-(s - t_sw) / tau)
        return np.where((-band <= e0) & (e0 <= band), lag, np.where(s <= t_sw, lin, tail))

    def _advance_actuators(self) -> None:
        c1, c2 = self.cw1, self.cw2
        # Ω(s) = Ωc + (Ω0 − Ωc) e^{−s/τm}
        self.hw1 = c1 + (self.aw1 - c1) * self.em_h
        self.hw2 = c2 + (self.aw2 - c2) * self.em_h
        self.aw1 = c1 + (self.aw1 - c1) * self.em_1
        self.aw2 = c2 + (self.aw2 - c2) * self.em_1
        dx0, dy0 = self.adx, self.ady
        h = self.h
        self.hdx = self._servo(dx0, self.cdx, 0.5 * h, self.es_h)
        self.hdy = self._servo(dy0, self.cdy, 0.5 * h, self.es_h)
        self.adx = self._servo(dx0, self.cdx, h, self.es_1)
        self.ady = self._servo(dy0, self.cdy, h, self.es_1)

    def wrench(self, w1: F64, w2: F64, dcx: F64, dcy: F64) -> tuple[F64, ...]:
        """(Tx, Ty, Tz, τφ, τθ, τψ) in body FLU per world (`Rotor.wrench`, eqs. 2–3)."""
        kb = self.kb
        w2s = w2 * w2
        sx = np.sin(dcx)
        cx = np.cos(dcx)
        sy = np.sin(dcy)
        cy = np.cos(dcy)
        lat_y = kb * sy * cx * w2s  # κβ sin δcy cos δcx Ω2²
        lat_x = kb * sx * w2s  # κβ sin δcx Ω2²
        sg = self.sg
        return (-sg * lat_y, -sg * lat_x, self.ka * w1 * w1 + kb * cx * cy * w2s,
                -self.d * lat_x, self.d * lat_y, self.gam1 * w1 * w1 - self.gam2 * w2s)

    # ---------------------------------------------------------------- disturbances
    def _eval_disturbance(self, t: Any) -> None:
        acc = self.dist.evaluate(t)
        self.fext, self.text, self.air = acc[0:3], acc[3:6], acc[9:12]
        self.gnorm = acc[6:9] if self.dist.has_norm_torque else None

    # ---------------------------------------------------------------- the step
    def step(self, w1: Any = None, w2: Any = None, dcx: Any = None, dcy: Any = None, armed: Any = True) -> None:
        """One physics step of every world; with no command the held one is kept."""
        if w1 is not None:
            self.command(w1, w2, dcx, dcy, armed)
        if self.backend == "numba":
            self._step_compiled()
            return
        self._advance_actuators()
        h = self.h
        if self._has_dist:
            self.dist.advance()
            # at the midpoint of the step, in each world's own time (the same floats as k·h + h/2)
            self._eval_disturbance(self.t + 0.5 * h if self.k0 is None else (self.k - self.k0) * h + 0.5 * h)
        wr0 = self.wr_end
        wrh = self.wrench(self.hw1, self.hw2, self.hdx, self.hdy)
        wr1 = self.wr_end = self.wrench(self.aw1, self.aw2, self.adx, self.ady)
        self._battery(h, self.hw1, self.hw2)
        old = self.x
        new = rk4(self, old, h, wr0, wrh, wr1)
        if self.gnd.on.any():
            t_end = self.t + h if self.k0 is None else (self.k - self.k0) * h + h
            self.gnd.step_numpy(self, old, new, wr0, wrh, wr1, t_end)
        bad = ~np.isfinite(new).all(axis=0)
        self.terminated |= bad
        if self.terminated.any():
            new = np.where(self.terminated, old, new)
        self.x = new
        self.k += 1
        self.t = self.k * h

    def _step_compiled(self) -> None:
        """`step` (after the command) by `kernel.step_worlds`: the state rows packed, one
        compiled loop over the worlds, unpacked as views."""
        if self.k0 is not None:
            raise ValueError("a spliced batch (per-world times) steps in the numpy form only")
        h = self.h
        if self._has_dist:
            self.dist.advance()
            self._eval_disturbance(self.t + 0.5 * h)
        act = np.array([self.aw1, self.aw2, self.adx, self.ady, self.cw1, self.cw2, self.cdx, self.cdy,
                        self.hw1, self.hw2, self.hdx, self.hdy, self.em_h, self.em_1, self.es_h, self.es_1,
                        self.stau])
        bat = np.array([self.p_av, self.r_int, self.charge, self.consumed_mah, self.consumed_wh,
                        self.power, self.voltage, self.current])
        wr = np.array(self.wr_end)
        x = self.x.copy()  # a new array per step, as the numpy form makes
        gn = self.gnorm if self.gnorm is not None else self.text
        c = self.gnd.arrays
        kernel.step_worlds(x, act, self._par, bat, np.ascontiguousarray(self.fext),
                           np.ascontiguousarray(self.text), np.ascontiguousarray(self.air),
                           np.ascontiguousarray(gn), self.dist.has_air, self.gnorm is not None,
                           self.terminated, h, wr, self.t + h, c.pb, c.npt, c.gp, c.pa, c.pf, c.cf, c.ci)
        self.x = x
        self.aw1, self.aw2, self.adx, self.ady = act[0], act[1], act[2], act[3]
        self.hw1, self.hw2, self.hdx, self.hdy = act[8], act[9], act[10], act[11]
        self.charge, self.consumed_mah, self.consumed_wh = bat[2], bat[3], bat[4]
        self.power, self.voltage, self.current = bat[5], bat[6], bat[7]
        self.wr_end = (wr[0], wr[1], wr[2], wr[3], wr[4], wr[5])
        self.k += 1
        self.t = self.k * h

    def _battery(self, dt: float, w1: F64, w2: F64) -> None:
        """`Battery.step`: P = (γ1|Ω1|³ + γ2|Ω2|³)/η + P_av, V the high root, charge integrated."""
        a1, a2 = np.abs(w1), np.abs(w2)
        p = (self.gam1 * a1 * a1 * a1 + self.gam2 * a2 * a2 * a2) * self.inv_eff + self.p_av
        ocv = self.ocv0 + self.docv * self.charge
        disc = ocv * ocv - 4.0 * p * self.r_int
        v = np.where(disc > 0.0, 0.5 * (ocv + np.sqrt(np.maximum(disc, 0.0))), 0.5 * ocv)
        i = np.where(v > 0.0, p / np.where(v > 0.0, v, 1.0), 0.0)
        self.power, self.voltage, self.current = p, v, i
        live = self.charge > 0.0
        self.consumed_mah = np.where(live, self.consumed_mah + i * dt / 3.6, self.consumed_mah)
        self.consumed_wh = np.where(live, self.consumed_wh + p * dt / 3600.0, self.consumed_wh)
        c = self.charge - i * dt / self.cap_as
        self.charge = np.where(live, np.where(c > 0.0, c, 0.0), self.charge)


def deriv(pl: BatchPlant, vx: F64, vy: F64, vz: F64, qw: F64, qx: F64, qy: F64, qz: F64,
          p: F64, q: F64, r: F64, wr: tuple[F64, ...]) -> tuple[F64, ...]:
    """(υ̇, q̇, Ω̇_b) of eq. (4) per world: `RigidBody._f`, the same operations."""
    fx, fy, fz, lx, ly, lz = wr
    f_ext, t_ext, air = pl.fext, pl.text, pl.air
    m = pl.m
    qyy, qzz, qxx = qy * qy, qz * qz, qx * qx
    qxy, qxz, qyz = qx * qy, qx * qz, qy * qz
    qwx, qwy, qwz = qw * qx, qw * qy, qw * qz
    ax = (1.0 - 2.0 * (qyy + qzz)) * fx + 2.0 * (qxy - qwz) * fy + 2.0 * (qxz + qwy) * fz + f_ext[0]
    ay = 2.0 * (qxy + qwz) * fx + (1.0 - 2.0 * (qxx + qzz)) * fy + 2.0 * (qyz - qwx) * fz + f_ext[1]
    az = 2.0 * (qxz - qwy) * fx + 2.0 * (qyz + qwx) * fy + (1.0 - 2.0 * (qxx + qyy)) * fz + f_ext[2]
    if pl.dist.has_air:
        # F_drag = −c |υ − w| (υ − w)  (c = 0 in a world without air: k = −0, ax + −0 = ax)
        rx, ry, rz = vx - air[0], vy - air[1], vz - air[2]
        k = -pl.c_drag * np.sqrt(rx * rx + ry * ry + rz * rz)
        ax = ax + k * rx
        ay = ay + k * ry
        az = az + k * rz
    jx, jy, jz = pl.jx, pl.jy, pl.jz
    g_norm = pl.gnorm
    if g_norm is not None:
        # Γext += J Ψ(η) Γ̄ext, the third row of R giving Ψ(η)
        r20 = 2.0 * (qxz - qwy)
        r21 = 2.0 * (qyz + qwx)
        r22 = 1.0 - 2.0 * (qxx + qyy)
        ct = np.sqrt(r21 * r21 + r22 * r22)
        g1, g2, g3 = g_norm[0], g_norm[1], g_norm[2]
        lx = lx + jx * (g1 + r20 * g3)
        ly = ly + jy * ((r22 * g2) / ct + r21 * g3)
        lz = lz + jz * ((-r21 * g2) / ct + r22 * g3)
    # J Ω̇ = Γ − Ω × JΩ
    hx, hy, hz = jx * p, jy * q, jz * r
    return (
        ax / m,
        ay / m,
        az / m - pl.g,
        0.5 * (-qx * p - qy * q - qz * r),
        0.5 * (qw * p + qy * r - qz * q),
        0.5 * (qw * q + qz * p - qx * r),
        0.5 * (qw * r + qx * q - qy * p),
        (lx + t_ext[0] - (q * hz - r * hy)) / jx,
        (ly + t_ext[1] - (r * hx - p * hz)) / jy,
        (lz + t_ext[2] - (p * hy - q * hx)) / jz,
    )


def rk4(pl: BatchPlant, st: F64, h: float, wr0: tuple[F64, ...], wrh: tuple[F64, ...],
        wr1: tuple[F64, ...]) -> F64:
    """The (13, N) state after h: `RigidBody.rk4`'s stages, q renormalized afterwards."""
    x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r = st
    h2 = 0.5 * h
    a1, b1, c1, w1, i1, j1, k1, p1, q1, r1 = deriv(pl, vx, vy, vz, qw, qx, qy, qz, p, q, r, wr0)
    vx2, vy2, vz2 = vx + h2 * a1, vy + h2 * b1, vz + h2 * c1
    a2, b2, c2, w2, i2, j2, k2, p2, q2, r2 = deriv(
        pl, vx2, vy2, vz2, qw + h2 * w1, qx + h2 * i1, qy + h2 * j1, qz + h2 * k1,
        p + h2 * p1, q + h2 * q1, r + h2 * r1, wrh)
    vx3, vy3, vz3 = vx + h2 * a2, vy + h2 * b2, vz + h2 * c2
    a3, b3, c3, w3, i3, j3, k3, p3, q3, r3 = deriv(
        pl, vx3, vy3, vz3, qw + h2 * w2, qx + h2 * i2, qy + h2 * j2, qz + h2 * k2,
        p + h2 * p2, q + h2 * q2, r + h2 * r2, wrh)
    vx4, vy4, vz4 = vx + h * a3, vy + h * b3, vz + h * c3
    a4, b4, c4, w4, i4, j4, k4, p4, q4, r4 = deriv(
        pl, vx4, vy4, vz4, qw + h * w3, qx + h * i3, qy + h * j3, qz + h * k3,
        p + h * p3, q + h * q3, r + h * r3, wr1)
    h6 = h / 6.0
    nw = qw + h6 * (w1 + 2.0 * (w2 + w3) + w4)
    nx = qx + h6 * (i1 + 2.0 * (i2 + i3) + i4)
    ny = qy + h6 * (j1 + 2.0 * (j2 + j3) + j4)
    nz = qz + h6 * (k1 + 2.0 * (k2 + k3) + k4)
    inv = 1.0 / np.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
    return np.array([
        x + h6 * (vx + 2.0 * (vx2 + vx3) + vx4),
        y + h6 * (vy + 2.0 * (vy2 + vy3) + vy4),
        z + h6 * (vz + 2.0 * (vz2 + vz3) + vz4),
        vx + h6 * (a1 + 2.0 * (a2 + a3) + a4),
        vy + h6 * (b1 + 2.0 * (b2 + b3) + b4),
        vz + h6 * (c1 + 2.0 * (c2 + c3) + c4),
        nw * inv, nx * inv, ny * inv, nz * inv,
        p + h6 * (p1 + 2.0 * (p2 + p3) + p4),
        q + h6 * (q1 + 2.0 * (q2 + q3) + q4),
        r + h6 * (r1 + 2.0 * (r2 + r3) + r4),
    ])
