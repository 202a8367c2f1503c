"""The stepping simulator: actuators → rotor wrench → disturbances → rigid body (RK4) → ground →
sensors, one fixed physics step per `step()` call.

Typical use::

    sim = Simulator({"initial": {"pos": [0, 0, 0.5]}, "inertia_scale": 1.5})
    meas = sim.step(cmd, armed=True)             # cmd.omega1, .omega2, .delta_cx, .delta_cy
    meas = sim.step_normalized(u0, u1, u2, u3)   # the simulator link's form
    sim.t, sim.pos, sim.euler, sim.landed, sim.imu, sim.disturbance

Ground contact (ours, `vehicle_sim.ground_contact`; docs/model.md#ground-contact-ours): the
gear's contact points push with spring–dampers and hold with Coulomb friction; the contact wrench
enters eq. (4) as an external force and torque. Far from the ground the step is the plain RK4
(bit for bit the flight without a ground). The world origin's height is the CoM's when the
vehicle rests level on flat ground (z = 0 on the ground, as before); the ground plane lies
h_f − δ below it (feet depth minus the rest compression). `landed`: in contact and at rest.
An impact faster than `gear.crash_speed` or a tilt beyond `gear.crash_tilt` while touching is
a crash: `crash` (why), `crash_t` (when), logged once.
"""

from __future__ import annotations

import logging
import math
from typing import Any, Protocol

from simlink.channels import denormalize_command
from simlink.frames import euler_to_quat, quat_to_euler, rotate_to_body
from simlink.home import DEFAULT_HOME, Home
from vehicle_sim.actuators import Actuators
from vehicle_sim.battery import Battery
from vehicle_sim.disturbances import Disturbances, parse_disturbances
from vehicle_sim.failures import FailureSet, parse_failure, parse_failures
from vehicle_sim.gps import degrade
from vehicle_sim.ground_contact import GroundContact, GroundPlane, applied_force
from vehicle_sim.rigid_body import (
    QW,
    QX,
    QY,
    QZ,
    VX,
    VY,
    VZ,
    RigidBody,
    State,
    X,
    Y,
    Z,
)
from vehicle_sim.rigid_body import P as IP
from vehicle_sim.rigid_body import Q as IQ
from vehicle_sim.rigid_body import R as IR
from vehicle_sim.rng import NormalStream
from vehicle_sim.rotor import Rotor, Wrench, hover_speeds
from vehicle_sim.schema import Node
from vehicle_sim.sensor_suite import SensorSuite
from vehicle_sim.sensors import Imu, ImuSample, StateMeasurement, StateSensor
from vehicle_sim.sim_config import SimConfig, load_config, load_config_file
from vehicle_sim.vehicle import ActuatorLimits, RotorParams

log = logging.getLogger(__name__)

Vec3 = tuple[float, float, float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)  # not Final: a Final tuple read as a default argument was unset (mypyc)


class CommandLike(Protocol):
    omega1: float
    omega2: float
    delta_cx: float
    delta_cy: float


class TrueDisturbance:
    """The disturbance acting now, physical and in the observers' normalized coordinates.

    A value: read it, do not write it. A plain class rather than a frozen dataclass because the
    scenario runner builds one per control tick for its truth columns, and a frozen dataclass's
    generated `__init__` (seven `object.__setattr__` calls, interpreted) cost ≈ 7 µs of the 9 µs
    `Simulator.disturbance` took on the compiled build (docs/benchmarks.md, "The scenario path").
    """

    __slots__ = ("t", "force", "torque", "fbar", "gbar", "drag", "air")

    def __init__(self, t: float, force: Vec3, torque: Vec3, fbar: Vec3, gbar: Vec3, drag: Vec3,
                 air: Vec3) -> None:
        self.t = t
        self.force = force  # F_ext, world [N] (scheduled forces + air drag)
        self.torque = torque  # Γext, body [N·m]
        self.fbar = fbar  # F̄ext = F_ext/m, world [m/s²]  (what ϑ1 estimates)
        self.gbar = gbar  # Γ̄ext = M_true⁻¹ Γext [rad/s²], η-coordinates (what ϑ2 estimates, up to ΔJ)
        self.drag = drag  # the air-drag part of `force` [N]
        self.air = air  # air velocity, world [m/s]

    def __repr__(self) -> str:
        return (f"TrueDisturbance(t={self.t!r}, force={self.force!r}, torque={self.torque!r}, "
                f"fbar={self.fbar!r}, gbar={self.gbar!r}, drag={self.drag!r}, air={self.air!r})")


class Simulator:
    """Fixed-step simulator of the coaxial vehicle; see the module docstring."""

    def __init__(self, config: Any = None, file: str = "<scenario>") -> None:
        self.home: Home = DEFAULT_HOME  # kept across resets (`set_home`)
        self.reset(config, file)

    @classmethod
    def from_file(cls, path: str) -> Simulator:
        return cls(load_config_file(path))

    # ------------------------------------------------------------------ reset
    def reset(self, config: Any = None, file: str = "<scenario>") -> None:
        """(Re)start from a scenario dict, a `SimConfig`, a YAML path or None (defaults).

        Raises ConfigError (file, key, allowed range) on bad input. Gust and noise streams restart
        from the seed, so a reset with the same scenario replays the same flight bit for bit.
        """
        if isinstance(config, SimConfig):
            cfg = config
        elif isinstance(config, str):
            cfg = load_config_file(config)
        else:
            cfg = load_config(config, file)
        self.cfg: SimConfig = cfg
        pv = cfg.plant
        self.dt: float = cfg.dt
        self.mass: float = pv.body.mass
        self.g: float = pv.body.g
        self.J: Vec3 = pv.body.inertia
        self.rotor: RotorParams = pv.rotor
        self._rotor = Rotor(pv.rotor)  # the same parameters as plain floats (eqs. 2–3 per step)
        self.limits: ActuatorLimits = pv.actuators
        self.body = RigidBody(pv.body.mass, pv.body.g, pv.body.inertia)
        self.dist: Disturbances = parse_disturbances(cfg.disturbances_node, self.mass, cfg.seed, self.dt)
        self._has_dist: bool = len(self.dist.elements) > 0
        self._c_drag: float = cfg.drag_coeff if self.dist.has_air else 0.0
        self._acc: list[float] = [0.0] * 12
        self._fext: Vec3 = ZERO3
        self._text: Vec3 = ZERO3
        self._gnorm: Vec3 | None = None
        self._gn_on: bool = False
        self._air: Vec3 = ZERO3
        ini = cfg.initial
        self.ground: bool = cfg.ground
        self.landed: bool = cfg.ground and ini.pos[2] <= 0.0
        gear = pv.gear
        # the ground plane: the feet's depth minus the rest compression below the origin
        self.ground_plane = GroundPlane(gear.rest_deflection(pv.body.mass, pv.body.g) - gear.foot_depth)
        self._gc: GroundContact | None = None
        if cfg.ground:
            self._gc = GroundContact(
                self.body, list(gear.feet) + list(gear.hull), len(gear.feet), self.ground_plane,
                gear.stiffness, gear.damping, gear.tangential_stiffness, gear.tangential_damping,
                gear.mu_static, gear.mu_kinetic, gear.slip_speed, gear.max_step, gear.crash_speed,
                gear.crash_tilt, cfg.dt)
        self._fc: Vec3 = ZERO3  # the contact force now, world (what the IMU feels beside T, F_ext)
        # below this CoM height (+ 2h|υz|) a contact point may reach the ground (GroundContact.clear)
        self._z_clear: float = math.inf if self._gc is None else self._gc.z_clear
        q = euler_to_quat(ini.euler[0], ini.euler[1], ini.euler[2])
        p, v, w = ini.pos, ini.vel, ini.rates
        # the true state (ξ, υ, q, Ω_b): one unboxed value in the compiled build (`s`: as a list)
        self._x: State = (p[0], p[1], p[2], v[0], v[1], v[2], q[0], q[1], q[2], q[3], w[0], w[1], w[2])
        rs0 = ini.rotor_speeds
        rs: tuple[float, float]
        if rs0 is None:  # at rest on the ground, hovering in the air
            rs = (0.0, 0.0) if self.landed else hover_speeds(pv)
        elif isinstance(rs0, str):  # "hover"
            rs = hover_speeds(pv)
        else:
            rs = (rs0[0], rs0[1])
        self.act = Actuators(self.limits, self.dt, (rs[0], rs[1], ini.swashplate[0], ini.swashplate[1]))
        a = self.act
        self._wr_end: Wrench = self._rotor.wrench(a.w1, a.w2, a.dx, a.dy)
        if self._gc is not None and self.landed:  # resting level on the ground: asleep
            wr = self._wr_end
            self._gc.sleep_with(self._x, applied_force(self._x, wr, ZERO3, ZERO3, 0.0),
                                (wr[3], wr[4], wr[5]))
            self._fc = self._gc.force
        self.k: int = 0
        self.t: float = 0.0
        seed = cfg.seed
        ss = cfg.state_sensor
        every = 1 if ss.rate_hz is None else round(cfg.physics_rate_hz / ss.rate_hz)
        self.sensor = StateSensor(
            ss, every, round(ss.delay * cfg.physics_rate_hz),
            {k: NormalStream(seed, f"sensors.state.{k}") for k in ("pos", "vel", "euler", "rates")},
        )
        ic = cfg.imu
        self._imu_ext: bool = ic.extended
        imu_streams = (("accel", "gyro", "bias") + (("bias_walk", "vibration") if ic.extended else ())
                       + (("calib",) if ic.calibrated else ()) + (("broadband",) if ic.broadband else ()))
        self._imu_bb: bool = ic.broadband  # the field vibration: generated every physics step
        self._imu = Imu(
            ic, 1 if ic.rate_hz is None else round(cfg.physics_rate_hz / ic.rate_hz),
            {k: NormalStream(seed, f"sensors.imu.{k}") for k in imu_streams}, self.dt,
        )
        self._kappa: Vec3 = (pv.rotor.kappa_alpha, pv.rotor.kappa_beta, pv.body.mass * pv.body.g)
        self._build_suite()
        if self._has_dist:
            self._eval_disturbance(0.0)
        self.sensor.prime(0.0, self.pos, self.vel, self.euler, self.rates)
        self._sample_imu()
        self.battery = Battery(cfg.battery, pv.rotor.gamma1, pv.rotor.gamma2)
        fl = parse_failures(cfg.disturbances_node, seed)
        self.failures = FailureSet(fl, seed)
        self._fail_on: bool = len(fl) > 0
        self._meas_out: StateMeasurement = self.sensor.latest
        # a sample made every step, noise-free and undelayed, is superseded by the next step's
        # (failures may keep per-step state: never skip with failures configured)
        sen, im = self.sensor, self._imu
        self._skippable: bool = (not self._fail_on and sen.every == 1 and sen.delay_steps == 0
                                 and not sen.noisy and im.every == 1 and not im.noisy
                                 and not im.cfg.extended)  # a bias walk must step at every sample
        if self._fail_on:
            self.failures.update(0.0, self.act)
            self._meas_out = self.failures.measurement(self.sensor.latest)
            self._sync_gps_failures()

    def _build_suite(self) -> None:
        """The magnetometer, barometer and GPS at `home` (fresh streams), sampled at this step."""
        self.aux = SensorSuite(self.cfg.sensor_suite, self.home, self.cfg.seed, self.cfg.physics_rate_hz)
        self.aux.step(self.k, self._x, self._thrust_frac())

    def set_home(self, home: Home) -> None:
        """Where the simulated world is on Earth (lat°, lon°, alt m AMSL): the GPS position and
        the barometer's altitude are relative to it. Call before stepping (the sensor streams
        restart); kept across `reset`."""
        self.home = (float(home[0]), float(home[1]), float(home[2]))
        self._build_suite()
        if self._fail_on:
            self._sync_gps_failures()

    def _thrust_frac(self) -> float:
        """Rotor thrust over weight, (κα Ω1² + κβ Ω2²)/(m g) (the barometer's ground effect)."""
        ka, kb, w = self._kappa
        a = self.act
        return (ka * a.w1 * a.w1 + kb * a.w2 * a.w2) / w

    def _sync_gps_failures(self) -> None:
        fl = self.failures
        if fl.gps_changed:
            self.aux.set_gps_degradation(degrade(fl.gps_active))
            fl.gps_changed = False

    def sensor_readout(self) -> SensorSuite:
        """The magnetometer / barometer / GPS outputs for the exchange at the current time
        (`simlink.measurement.AuxReadout`)."""
        return self.aux.readout(self.t, self._x[Z], self._thrust_frac())

    # ------------------------------------------------------------------ failure injection
    def inject_failure(self, spec: dict[str, Any]) -> str:
        """Start a failure now (a `failures` list entry; `t_start` defaults to now); logged.
        Returns its name (for `clear_failure`). Raises ConfigError on a bad entry."""
        fs = self.failures
        f = parse_failure(Node.root(spec, "<runtime failure>"), fs.next_index(), self.cfg.seed, self.t)
        fs.add(f, self.t, self.act)
        self._fail_on = True
        self._skippable = False
        self._meas_out = fs.measurement(self.sensor.latest)
        self._sync_gps_failures()
        return f.name

    def clear_failure(self, which: str | None = None) -> list[str]:
        """End failures now: all (None), or by name or type; returns the names cleared."""
        names = self.failures.clear(which, self.t)
        self._meas_out = self.failures.measurement(self.sensor.latest)
        self._sync_gps_failures()
        return names

    # ------------------------------------------------------------------ stepping
    def step(self, cmd: CommandLike, armed: bool = True) -> StateMeasurement:
        """Advance one physics step with a physical command (Ω [rad/s], δ [rad])."""
        return self.step_physical(cmd.omega1, cmd.omega2, cmd.delta_cx, cmd.delta_cy, armed)

    def step_normalized(self, u0: float, u1: float, u2: float, u3: float, armed: bool = True) -> StateMeasurement:
        """Advance one step with the link's normalized command (Ω/Ω_max ∈ [0,1], δ/δ_max ∈ [−1,1])."""
        w1, w2, dx, dy = denormalize_command(self.limits, u0, u1, u2, u3)
        return self.step_physical(w1, w2, dx, dy, armed)

    def step_held(self, u0: float, u1: float, u2: float, u3: float, armed: bool, n: int) -> StateMeasurement:
        """`n` steps under one normalized command held throughout (one exchange of the link).

        The same flight as n `step_normalized` calls, cheaper: the command is checked and
        limited once, and a noise-free, undelayed sample that the next step replaces before
        anyone can read it is not made (`_advance(visible=False)`).
        """
        w1, w2, dx, dy = denormalize_command(self.limits, u0, u1, u2, u3)
        self._command(w1, w2, dx, dy, armed)
        for _ in range(n - 1):
            self._advance(False)
        return self._advance(True)

    def step_physical(self, omega1: float, omega2: float, delta_cx: float, delta_cy: float, armed: bool = True) -> StateMeasurement:
        self._command(omega1, omega2, delta_cx, delta_cy, armed)
        return self._advance(True)

    def _command(self, omega1: float, omega2: float, delta_cx: float, delta_cy: float, armed: bool) -> None:
        # x − x is 0.0 for every finite x and NaN for ±inf and NaN: one test for the four
        # (math.isfinite is a Python-level call from compiled code)
        if (omega1 - omega1) + (omega2 - omega2) + (delta_cx - delta_cx) + (delta_cy - delta_cy) != 0.0:
            raise ValueError(f"non-finite actuator command {(omega1, omega2, delta_cx, delta_cy)!r}")
        self.act.command(omega1, omega2, delta_cx, delta_cy, armed)

    def _advance(self, visible: bool) -> StateMeasurement:
        """One physics step under the held command. `visible` False: the caller steps again
        before reading anything, so samples the next step supersedes are skipped."""
        act = self.act
        act.advance()
        s = self._x
        h = self.dt
        rp = self._rotor
        fl = self.failures
        g1 = g2 = 1.0  # √efficiency per rotor (1.0: no failure; x·1.0 == x)
        if self._fail_on:
            fl.update(self.t, act)
            if fl.servo_on:
                fl.apply_servo(act, h)
            if fl.gps_changed:
                self._sync_gps_failures()
            g1, g2 = fl.gain1, fl.gain2
        if self._has_dist:
            self.dist.advance()
            self._eval_disturbance(self.t + 0.5 * h)
        f_ext, t_ext = self._fext, self._text
        wr0 = self._wr_end  # the actuator state at the step start is the last step's end state
        wrh = rp.wrench(act.h_w1 * g1, act.h_w2 * g2, act.h_dx, act.h_dy)
        wr1 = self._wr_end = rp.wrench(act.w1 * g1, act.w2 * g2, act.dx, act.dy)
        self.battery.step(h, act.h_w1, act.h_w2)  # P = γ1Ω1³ + γ2Ω2³ over the step (mid-step Ω)
        gc = self._gc
        vz = s[VZ]
        if (gc is not None and gc.asleep and wr1 == gc.rest_wr and f_ext == gc.rest_f and t_ext == gc.rest_t
                and not self._gn_on):
            pass  # asleep and every input as in the last step: the same state, the same reaction
        # clear of the ground (no point can reach it this step): the plain RK4, no contact code
        elif gc is None or (not gc.active and s[Z] - self._z_clear > 2.0 * h * (vz if vz > 0.0 else -vz)):
            s = self._x = self.body.rk4(s, h, wr0, wrh, wr1, f_ext, t_ext, self._air, self._c_drag, self._gnorm)
        else:
            s = self._x = self._contact_step(gc, s, h, wr0, wrh, wr1, f_ext, t_ext)
        self.k += 1
        k = self.k
        t = self.t = k * h
        sen = self.sensor
        if self._imu_bb:
            self._imu.vib_step(act.w1, self.limits.omega_max)
        if visible or not self._skippable:
            if k % sen.every == 0:
                sen.push_state(k, t, s)
            if sen.delay_steps:
                sen.release(k)
            if k % self._imu.every == 0:
                self._sample_imu()
        aux = self.aux
        if k >= aux.next_k:  # a magnetometer / barometer / GPS sample or a GPS output is due
            aux.step(k, s, self._thrust_frac(), self.battery.current, self._air)
        if self._fail_on:
            self._meas_out = fl.measurement(sen.latest)
            return self._meas_out
        return sen.latest

    def set_disturbances(self, dist: Disturbances) -> None:
        """Replace the schedule mid-run (runtime injection, `vehicle_sim.injection`); takes effect
        from the next step."""
        self.dist = dist
        self._has_dist = len(dist.elements) > 0
        self._c_drag = self.cfg.drag_coeff if dist.has_air else 0.0
        self._eval_disturbance(self.t)

    def _eval_disturbance(self, t: float) -> None:
        """Fill the held F_ext (world), Γext (body) and air velocity for the coming step."""
        acc = self._acc
        self.dist.evaluate(t, acc)
        self._fext = (acc[0], acc[1], acc[2])
        self._text = (acc[3], acc[4], acc[5])
        # Γ̄ext of the normalized reading: the integrator applies Γext = M_true(η) Γ̄ext per stage
        self._gnorm = (acc[6], acc[7], acc[8]) if self.dist.has_norm_torque else None
        # a normalized torque acting now (not only scheduled): a resting vehicle cannot sleep
        self._gn_on = self._gnorm is not None and (acc[6] != 0.0 or acc[7] != 0.0 or acc[8] != 0.0)
        self._air = (acc[9], acc[10], acc[11])

    def _contact_step(self, gc: GroundContact, s: State, h: float, wr0: Wrench, wrh: Wrench,
                      wr1: Wrench, f_ext: Vec3, t_ext: Vec3) -> State:
        """The step with the ground: asleep (held while the applied wrench stays), clear of it
        (the plain RK4), or the contact-aware RK4; then `landed` and a crash's log line."""
        air, c = self._air, self._c_drag
        if gc.asleep and self._gn_on:  # a normalized torque acts: not at rest
            gc.wake()
        if gc.asleep:
            fa = applied_force(s, wr1, f_ext, air, c)
            if not gc.wakes(fa, (wr1[3] + t_ext[0], wr1[4] + t_ext[1], wr1[5] + t_ext[2])):
                gc.hold(fa)
                gc.rest_wr, gc.rest_f, gc.rest_t = wr1, f_ext, t_ext
                if c != 0.0:  # the drag depends on the air, which the fast test does not compare
                    gc.rest_f = (math.nan, 0.0, 0.0)
                self._fc = gc.force
                return s
        if gc.clear(s, h):
            gc.leave()
            self._fc = ZERO3
            self.landed = False
            return self.body.rk4(s, h, wr0, wrh, wr1, f_ext, t_ext, air, c, self._gnorm)
        s = gc.step(s, h, wr0, wrh, wr1, f_ext, t_ext, air, c, self._gnorm, self._gn_on, self.t + h)
        self._fc = gc.force
        self.landed = gc.at_rest(s)
        if gc.new_crash:
            log.warning("CRASH at t=%.3f s: %s (x=%.2f y=%.2f z=%.2f m, tilt %.0f°)", gc.crash_t,
                        gc.crash, s[X], s[Y], s[Z],
                        math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (s[QX] * s[QX] + s[QY] * s[QY]))))))
        return s

    @property
    def crash(self) -> str:
        """Why the vehicle crashed ("" when it has not): an impact or a tip-over (latched)."""
        return "" if self._gc is None else self._gc.crash

    @property
    def crash_t(self) -> float | None:
        """When it crashed [s] (None when it has not)."""
        gc = self._gc
        return None if gc is None or gc.crash == "" else gc.crash_t

    @property
    def contact_force(self) -> Vec3:
        """The ground's force on the vehicle now, world [N] (zero in the air)."""
        return self._fc

    @property
    def asleep(self) -> bool:
        """At rest on the ground with the state held (`vehicle_sim.ground_contact`)."""
        return self._gc is not None and self._gc.asleep

    def _sample_imu(self) -> None:
        s = self._x
        # f_b = Rᵀ(υ̇ + g e3) = (T + Rᵀ(F_ext + F_drag + F_contact))/m, T the body rotor force (eq. 4)
        tx, ty, tz = self._wr_end[0], self._wr_end[1], self._wr_end[2]
        fx, fy, fz = self._fext
        c = self._c_drag
        if c != 0.0:
            air = self._air
            rx, ry, rz = s[VX] - air[0], s[VY] - air[1], s[VZ] - air[2]
            kd = -c * math.sqrt(rx * rx + ry * ry + rz * rz)
            fx, fy, fz = fx + kd * rx, fy + kd * ry, fz + kd * rz
        fc = self._fc
        if fc[0] != 0.0 or fc[1] != 0.0 or fc[2] != 0.0:
            fx, fy, fz = fx + fc[0], fy + fc[1], fz + fc[2]
        if fx != 0.0 or fy != 0.0 or fz != 0.0:
            bx, by, bz = rotate_to_body(s[QW], s[QX], s[QY], s[QZ], fx, fy, fz)
            tx, ty, tz = tx + bx, ty + by, tz + bz
        m = self.mass
        f_b = (tx / m, ty / m, tz / m)
        if self._imu_ext:
            self._imu.sample_extended(self.t, f_b, (s[IP], s[IQ], s[IR]), self.act.w1, self.limits.omega_max)
        else:
            self._imu.sample(self.t, f_b, (s[IP], s[IQ], s[IR]))

    # ------------------------------------------------------------------ true state (read only)
    @property
    def s(self) -> list[float]:
        """The true state (ξ, υ, q (w, x, y, z), Ω_b) as a new list of 13 floats (a copy)."""
        return list(self._x)

    @property
    def pos(self) -> Vec3:
        s = self._x
        return (s[0], s[1], s[2])

    @property
    def vel(self) -> Vec3:
        s = self._x
        return (s[3], s[4], s[5])

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        """(w, x, y, z), body FLU → world NWU."""
        s = self._x
        return (s[6], s[7], s[8], s[9])

    @property
    def euler(self) -> Vec3:
        s = self._x
        return quat_to_euler(s[6], s[7], s[8], s[9])

    @property
    def rates(self) -> Vec3:
        s = self._x
        return (s[10], s[11], s[12])

    @property
    def rotor_speeds(self) -> tuple[float, float]:
        return (self.act.w1, self.act.w2)

    @property
    def swashplate(self) -> tuple[float, float]:
        return (self.act.dx, self.act.dy)

    @property
    def measurement(self) -> StateMeasurement:
        """The state measurement as delivered (after any injected measurement failure)."""
        return self._meas_out if self._fail_on else self.sensor.latest

    @property
    def imu(self) -> ImuSample:
        return self._imu.latest

    @property
    def disturbance(self) -> TrueDisturbance:
        """The true disturbance at the current time `t` and state (computed on demand)."""
        acc = [0.0] * 12
        if self._has_dist:
            self.dist.evaluate(self.t, acc)
        s = self._x
        air = (acc[9], acc[10], acc[11])
        drag = ZERO3
        if self._c_drag != 0.0 and not self.landed:
            rx, ry, rz = s[3] - air[0], s[4] - air[1], s[5] - air[2]
            k = -self._c_drag * math.sqrt(rx * rx + ry * ry + rz * rz)
            drag = (k * rx, k * ry, k * rz)
        f = (acc[0] + drag[0], acc[1] + drag[1], acc[2] + drag[2])
        m = self.mass
        phi, th, _ = self.euler
        sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(th), math.cos(th)
        jx, jy, jz = self.J
        gx, gy, gz = acc[6], acc[7], acc[8]
        # physical part → Γ̄ = Ψ⁻¹(η) J⁻¹ Γ;  normalized part is Γ̄ itself
        px, py, pz = acc[3] / jx, acc[4] / jy, acc[5] / jz
        if abs(ct) > 1e-12:
            tt = st / ct
            gbar = (
                gx + px + sf * tt * py + cf * tt * pz,
                gy + cf * py - sf * pz,
                gz + (sf * py + cf * pz) / ct,
            )
        else:  # θ = ±π/2: M(η) is singular, Γ̄ext is undefined (only the Euler form breaks here)
            nan = math.nan
            gbar = (nan, nan, nan)
        torque = (
            acc[3] + jx * (gx - st * gz),
            acc[4] + jy * (cf * gy + sf * ct * gz),
            acc[5] + jz * (-sf * gy + cf * ct * gz),
        )
        return TrueDisturbance(self.t, f, torque, (f[0] / m, f[1] / m, f[2] / m), gbar, drag, air)

    def truth_row(self) -> tuple[float, ...]:
        """ξ, υ, η (ZYX) and F̄ext, Γ̄ext now: the 15 truth values a scenario logs beside each
        tick's row, in one compiled call (each value boxed once, straight into the tuple)."""
        s = self._x
        d = self.disturbance
        e = self.euler
        fb, gb = d.fbar, d.gbar
        return (s[0], s[1], s[2], s[3], s[4], s[5], e[0], e[1], e[2],
                fb[0], fb[1], fb[2], gb[0], gb[1], gb[2])
