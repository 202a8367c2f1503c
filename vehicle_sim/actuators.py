"""Rotor-speed and swashplate-servo dynamics with limits (our assumptions,
docs/model.md#actuators-ours).

Models (commands are held constant over a physics step, i.e. zero-order hold):
- rotor speed: Ω̇ = (Ωc − Ω)/τm, with Ωc clamped to [Ω_min, Ω_max] while armed and Ωc = 0 when
  disarmed (the rotors spin down; Ω_min is an armed idle).
- swashplate servo, per axis: δ̇ = clamp((δc − δ)/τs, −δ̇max, δ̇max), δc clamped to [−δmax, δmax]
  (so |δ| ≤ δmax always); δc = 0 (centred) when disarmed.

Both are solved EXACTLY over a step (exponential, or a linear rate-limited segment followed by
the exponential), and sampled at the RK4 stage times 0, h/2, h, so the rigid-body integrator sees
the true continuous actuator outputs instead of a per-step hold.

The link carries the commands normalized (`simlink.channels.normalize_command` /
`denormalize_command`); this module works in physical units.
"""

from __future__ import annotations

import math

from vehicle_sim.vehicle import ActuatorLimits

Command4 = tuple[float, float, float, float]


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def _servo_at(d0: float, dc: float, s: float, e_s: float, tau: float, rmax: float) -> float:
    """Exact solution of δ̇ = clamp((δc − δ)/τ, ±rmax) at time s from δ(0) = d0 (e_s = e^{−s/τ})."""
    e0 = dc - d0
    band = rmax * tau  # |δc − δ| below which the lag, not the rate limit, is active
    if -band <= e0 <= band:
        return dc - e0 * e_s
    sgn = 1.0 if e0 > 0.0 else -1.0
    t_sw = (abs(e0) - band) / rmax  # end of the rate-limited (linear) segment
    if s <= t_sw:
        return d0 + sgn * rmax * s
    return dc - sgn * band * math.exp(-(s - t_sw) / tau)


class Actuators:
    """Actuator states Ω1, Ω2, δcx, δcy and their values at the RK4 stage times of one step."""

    __slots__ = (
        "lim", "dt", "_em_h", "_em_1", "_es_h", "_es_1",
        "_wmin", "_wmax", "_dmax", "_stau", "_srate",  # the limits as plain floats (read per step)
        "w1", "w2", "dx", "dy",  # actual outputs at the current time
        "c_w1", "c_w2", "c_dx", "c_dy",  # commands after limits (held over the step)
        "armed",
        "h_w1", "h_w2", "h_dx", "h_dy",  # outputs at mid-step (after advance)
        "p_w1", "p_w2", "p_dx", "p_dy",  # outputs at the start of the last step
    )

    def __init__(self, lim: ActuatorLimits, dt: float, initial: Command4 = (0.0, 0.0, 0.0, 0.0)) -> None:
        self.lim = lim
        self.dt = dt
        self._wmin: float = lim.omega_min
        self._wmax: float = lim.omega_max
        self._dmax: float = lim.delta_max
        self._stau: float = lim.servo_tau
        self._srate: float = lim.servo_rate_max
        self._em_h = math.exp(-0.5 * dt / lim.motor_tau)
        self._em_1 = math.exp(-dt / lim.motor_tau)
        self._es_h = math.exp(-0.5 * dt / lim.servo_tau)
        self._es_1 = math.exp(-dt / lim.servo_tau)
        self.reset(initial)

    def reset(self, initial: Command4) -> None:
        w1, w2, dx, dy = initial
        lim = self.lim
        self.w1 = _clamp(w1, 0.0, lim.omega_max)
        self.w2 = _clamp(w2, 0.0, lim.omega_max)
        self.dx = _clamp(dx, -lim.delta_max, lim.delta_max)
        self.dy = _clamp(dy, -lim.delta_max, lim.delta_max)
        self.c_w1, self.c_w2, self.c_dx, self.c_dy = self.w1, self.w2, self.dx, self.dy
        self.armed = False
        self.h_w1, self.h_w2, self.h_dx, self.h_dy = self.w1, self.w2, self.dx, self.dy
        self.p_w1, self.p_w2, self.p_dx, self.p_dy = self.w1, self.w2, self.dx, self.dy

    def command(self, omega1: float, omega2: float, delta_cx: float, delta_cy: float, armed: bool) -> None:
        """Set the held command (physical units); applies the limits and the disarmed rule."""
        self.armed = armed
        if armed:
            lo, hi = self._wmin, self._wmax
            self.c_w1 = _clamp(omega1, lo, hi)
            self.c_w2 = _clamp(omega2, lo, hi)
            dm = self._dmax
            self.c_dx = _clamp(delta_cx, -dm, dm)
            self.c_dy = _clamp(delta_cy, -dm, dm)
        else:
            self.c_w1 = self.c_w2 = self.c_dx = self.c_dy = 0.0

    def advance(self) -> None:
        """Move the outputs one step; keeps start (p_*), mid (h_*) and end (current) values."""
        self.p_w1, self.p_w2, self.p_dx, self.p_dy = self.w1, self.w2, self.dx, self.dy
        c1, c2 = self.c_w1, self.c_w2
        # Ω(s) = Ωc + (Ω0 − Ωc) e^{−s/τm}
        self.h_w1 = c1 + (self.w1 - c1) * self._em_h
        self.h_w2 = c2 + (self.w2 - c2) * self._em_h
        self.w1 = c1 + (self.w1 - c1) * self._em_1
        self.w2 = c2 + (self.w2 - c2) * self._em_1
        tau, r, dt = self._stau, self._srate, self.dt
        band = r * tau
        dx0, dy0 = self.dx, self.dy
        cx, cy = self.c_dx, self.c_dy
        ex, ey = cx - dx0, cy - dy0
        if -band <= ex <= band and -band <= ey <= band:
            # both servos in the lag band (the usual case): δ(s) = δc − (δc − δ0) e^{−s/τ},
            # `_servo_at` inlined
            self.h_dx = cx - ex * self._es_h
            self.h_dy = cy - ey * self._es_h
            self.dx = cx - ex * self._es_1
            self.dy = cy - ey * self._es_1
            return
        self.h_dx = _servo_at(dx0, cx, 0.5 * dt, self._es_h, tau, r)
        self.h_dy = _servo_at(dy0, cy, 0.5 * dt, self._es_h, tau, r)
        self.dx = _servo_at(dx0, cx, dt, self._es_1, tau, r)
        self.dy = _servo_at(dy0, cy, dt, self._es_1, tau, r)
