"""The autopilot's fixed-rate loop, clocked by the simulator's time, and its tick statistics.

One exchange with the simulator = one decoded measurement at lockstep time t. `AutopilotCore`
runs every control tick due by t (ticks at k·Δt, Δt = 1/rate; at 500 Hz with 500 Hz exchanges
exactly one) through commander → guidance → controller → mixer, and returns the normalized
actuator channels for t. Motors are off (all channels 0, not armed) while disarmed.

The core is transport-free: `autopilot.app` feeds it from UDP, `sitl_tools.inprocess` from memory,
with the same encoded messages, so both give the same flight. The split of a tick into
`on_measurement` (critical path: measurement in → controls out) and `after_tick` (statistics,
log row, script bookkeeping) lets the caller send the controls first, so logging runs while the
simulator steps.

Tick statistics (wall clock, `time.perf_counter`):
- period: wall time between successive tick starts;
- compute: tick start (datagram received) → controls encoded and sent;
- lateness: tick start − the wall time it was due. The due time of a tick at simulated time t in a
  run paced at speed s is `t/s + c`, with c the smallest `wall − t/s` seen (the fastest delivery),
  so lateness ≥ 0 measures jitter and delay against the best observed case. Unpaced (s = 0) runs
  have no deadline: lateness is NaN.
- missed: ticks whose due time passed more than one period before they ran, plus ticks skipped
  because simulated time jumped past them.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Final

from autopilot.commander.types import Event, Setpoint
from autopilot.control.airframe import AirframeModel
from autopilot.control.chain import attitude_tick, control_tick
from autopilot.control.mixer import Mixer
from autopilot.control.types import ActuatorCommand, Wrench
from autopilot.estimation.reset_blend import ResetBlender
from autopilot.estimation.truth import TruthEstimator
from autopilot.sensors import SensorInput
from autopilot.stages import (
    CommanderStage,
    ControllerStage,
    EstimatorStage,
    MixerStage,
    ScriptStage,
)
from simlink.channels import normalize_command

log = logging.getLogger(__name__)

NAN: Final = math.nan
Vec3 = tuple[float, float, float]
Row = tuple[Any, ...]  # one tick's values, in ROW_COLUMNS order


class TruthSample:
    """The simulator's state sample of an exchange as it arrived, before an estimator replaced
    it: what the flight log records as groundtruth (PX4 SITL's *_groundtruth topics).

    A plain class, not a frozen dataclass: one is built per exchange on the EKF, and the
    compiled build runs a dataclass's generated `__init__` as Python (docs/benchmarks.md)."""

    def __init__(self, t: float, pos: Vec3, vel: Vec3, euler: Vec3, rates: Vec3,
                 have_state: bool) -> None:
        self.t = t
        self.pos = pos
        self.vel = vel
        self.euler = euler
        self.rates = rates
        self.have_state = have_state


@dataclass(slots=True)
class TickWindow:
    """Aggregates over a reporting window (reset after each GCS report)."""

    n: int = 0  # ticks finished in the window
    n_periods: int = 0  # periods measured in the window
    period_sum: float = 0.0
    period_max: float = 0.0
    compute_sum: float = 0.0
    compute_max: float = 0.0
    late_max: float = 0.0

    def reset(self) -> None:
        self.n = self.n_periods = 0
        self.period_sum = self.period_max = 0.0
        self.compute_sum = self.compute_max = 0.0
        self.late_max = 0.0


@dataclass(slots=True)
class TickStats:
    """Per-tick statistics of the fixed-rate loop (see module docstring for the definitions)."""

    period_nominal: float  # Δt [s]
    speed: float = 0.0  # pacing of the run (0 = unpaced, lateness undefined)
    ticks: int = 0
    missed: int = 0
    period: float = NAN  # last tick's values [s]
    compute: float = NAN
    lateness: float = NAN
    compute_max: float = 0.0
    lateness_max: float = 0.0
    window: TickWindow = field(default_factory=TickWindow)
    _last_start: float = NAN
    _offset: float = math.inf  # c = min(wall − t/s)

    def start(self, t_sim: float, wall: float) -> None:
        """A tick for simulated time t_sim began at wall time `wall`."""
        self.ticks += 1
        w = self.window
        if self._last_start == self._last_start:  # not NaN
            p = wall - self._last_start
            self.period = p
            w.n_periods += 1
            w.period_sum += p
            if p > w.period_max:
                w.period_max = p
        self._last_start = wall
        if self.speed > 0.0:
            x = wall - t_sim / self.speed
            if x < self._offset:
                self._offset = x
            late = x - self._offset
            self.lateness = late
            if late > self.lateness_max:
                self.lateness_max = late
            if late > w.late_max:
                w.late_max = late
            if late > self.period_nominal / self.speed:
                self.missed += 1

    def finish(self, wall_done: float) -> None:
        """The tick's controls were sent at `wall_done`."""
        c = wall_done - self._last_start
        self.compute = c
        if c > self.compute_max:
            self.compute_max = c
        w = self.window
        w.n += 1
        w.compute_sum += c
        if c > w.compute_max:
            w.compute_max = c

    def rebase(self) -> None:
        """Forget the wall-clock anchor (after a hold or a reconnect, the schedule restarts)."""
        self._last_start = NAN
        self._offset = math.inf


# Column names of a per-tick row (CSV header and `sitl_tools.inprocess` results), internal frame
# (NWU world, FLU body, ZYX Euler angles). δ1…δ4 = the backstepping errors, ϑ1/ϑ2 = the FTDO
# estimates, u0…u3 = the normalized channels sent to the simulator.
def _v(name: str) -> list[str]:
    return [f"{name}_x", f"{name}_y", f"{name}_z"]


ROW_COLUMNS: tuple[str, ...] = tuple(
    ["t", "t_meas", *_v("pos"), *_v("vel"), "roll", "pitch", "yaw", *_v("rate"),
     *_v("ref_pos"), *_v("ref_vel"), *_v("ref_acc"), "ref_yaw", "ref_yaw_rate",
     *_v("delta1"), *_v("delta2"), *_v("delta3"), *_v("delta4"),
     *_v("theta1"), *_v("theta2"), "roll_d", "pitch_d", "yaw_d",
     "thrust", *_v("torque"), "thrust_ach", *_v("torque_ach"),
     "omega1_cmd", "omega2_cmd", "delta_cx_cmd", "delta_cy_cmd", "u0", "u1", "u2", "u3",
     "sat_thr_hi", "sat_thr_lo", "sat_roll", "sat_pitch", "sat_yaw", "held",
     "armed", "motors_on", "mode",
     "tick_period", "tick_compute", "tick_lateness", "ticks_missed"]
)
#: columns that depend on the wall clock (excluded when comparing runs for determinism)
WALL_COLUMNS = ("tick_period", "tick_compute", "tick_lateness", "ticks_missed")

_OFF = (0.0, 0.0, 0.0, 0.0)


def _command_tuple(c: ActuatorCommand) -> tuple[float, float, float, float]:
    return (c.omega1, c.omega2, c.delta_cx, c.delta_cy)


class AutopilotCore:
    """Commander → guidance → controller → mixer at a fixed rate on the simulator's clock.

    Each stage is called once per tick through its typed interface (`autopilot.stages`): the
    commander (which runs guidance) gives the `Setpoint`, the controller the `Wrench` it wants,
    the mixer what the actuators can achieve of it, and the controller is told that (its
    observers integrate the achieved wrench). The airframe gives the actuator limits (spool-up
    and the simulator-link normalization) and J for the blind descent's Γa = J α.
    """

    def __init__(self, commander: CommanderStage, controller: ControllerStage,
                 airframe: AirframeModel, rate_hz: float = 500.0,
                 script: ScriptStage | None = None,
                 speed: float = 0.0, stale_after: float = 0.1,
                 mixer: MixerStage | None = None,
                 estimator: EstimatorStage | None = None) -> None:
        if not (math.isfinite(rate_hz) and 1.0 <= rate_hz <= 10000.0):
            raise ValueError(f"--rate must be in [1, 10000] Hz, got {rate_hz!r}")
        self.commander = commander
        self.controller = controller
        self.airframe = airframe
        self.mixer: MixerStage = mixer if mixer is not None else Mixer(airframe)
        self.mixer.configure(controller.mixer_settings)
        self.truth_sample: TruthSample | None = None
        self.estimator = estimator if estimator is not None else TruthEstimator()
        self.reset_blender: ResetBlender | None = None  # set with an estimator that resets
        self.period_usec = int(round(1e6 / rate_hz))
        self.stats = TickStats(self.period_usec * 1e-6, speed=speed)
        self._estimator: EstimatorStage  # both set by the `estimator` setter just below
        self._keep_truth: bool
        self.script = script
        self.stale_after = stale_after
        self.t0_usec: int | None = None  # first exchange time (script times are relative to it)
        self._next_tick: int | None = None
        self._u: tuple[float, float, float, float] = _OFF
        self._armed = False
        self._ticked = False
        self._setpoint: Setpoint | None = None
        self._cmd: tuple[float, float, float, float] = _OFF
        # the command held while the controller cannot run on its input (hover until a good tick)
        self._held = _command_tuple(self.mixer.hover())
        self._meas: SensorInput | None = None
        self._t = 0.0
        self.last_reply_usec = -1  # exchange time of the last reply (to answer a resend in kind)
        # magnetometer and barometer samples received so far (HIGHRES_IMU's fields_updated)
        self.mag_samples = 0
        self.baro_samples = 0
        # commander events / mission items reached since the last `take_events` (kept only once
        # a consumer has asked: the ground-station services poll less often than they tick)
        self._collect = False
        self._events: list[Event] = []
        self._reached: list[int] = []

    # -- critical path ------------------------------------------------------------------------
    def on_measurement(self, m: SensorInput,
                       wall: float) -> tuple[float, float, float, float, bool]:
        """Run the ticks due by exchange time m.time_usec; return (u0, u1, u2, u3, armed)."""
        tu = m.time_usec
        if tu == self.last_reply_usec:  # the simulator re-sent an exchange: same answer
            self._ticked = False
            return (*self._u, self._armed)
        self.last_reply_usec = tu
        if m.mag_fresh:
            self.mag_samples += 1
        if m.baro_fresh:
            self.baro_samples += 1
        if self._keep_truth and m.state_fresh:  # a new ODOMETRY: the decoder's object holds
            # the simulator's sample only in the exchange that brought it (in the others, the
            # estimate the EKF wrote into it the exchange before)
            self.truth_sample = TruthSample(m.t, m.pos, m.vel, m.euler, m.rates, m.have_state)
        m = self._estimator.update(m)  # truth: m itself; ekf: the estimate in m's state sample
        if self._next_tick is None or tu < self._next_tick - self.period_usec:
            # first exchange, or the simulator's clock went back (it was restarted)
            if self._next_tick is not None:
                log.warning("simulator time went back to %.3f s; re-syncing the loop", tu * 1e-6)
            self.t0_usec = tu
            self._next_tick = tu
            self.stats.rebase()
        if tu < self._next_tick:
            self._ticked = False
            return (*self._u, self._armed)
        skipped = (tu - self._next_tick) // self.period_usec
        if skipped:
            self.stats.missed += skipped
        self._next_tick += (skipped + 1) * self.period_usec
        t = tu * 1e-6
        self.stats.start(t, wall)
        self._tick(t, m)
        self._ticked = True
        return (*self._u, self._armed)

    def _tick(self, t: float, m: SensorInput) -> None:
        cmdr = self.commander
        link_ok = m.have_state and (t - m.t) <= self.stale_after
        ctl = self.controller
        it = ctl.internals
        sp = cmdr.update(t, m, link_ok, it.thrust_achieved, it.saturation.any())
        # the landed state goes back to the estimator (its ground constraints from the next
        # exchange on), through its stage interface: it never reads the commander
        self._estimator.set_land_state(sp.landed, sp.armed)
        if self.reset_blender is not None:  # an estimator reset shifts the reference (ekf only)
            sp.reference = self.reset_blender.apply(t, sp.reference)
        if self._collect:
            if sp.events:
                self._events.extend(sp.events)
            if sp.reached:
                self._reached.extend(sp.reached)
        mixer = self.mixer
        if ctl.mixer_settings is not mixer.settings:  # a gain change or a controller switch
            mixer.configure(ctl.mixer_settings)
        if sp.reset_controller:
            ctl.reset(t, m)
            self._held = _command_tuple(mixer.hover())
        if sp.motors_on:
            ol = sp.open_loop
            if ol is None:
                att = sp.attitude
                mix = (control_tick(ctl, mixer, t, m, sp.reference) if att is None
                       else attitude_tick(ctl, mixer, t, m, att))
                if mix is None:  # the controller cannot run on this input: hold
                    w1, w2, dcx, dcy = self._held
                else:
                    w1, w2, dcx, dcy = mix.omega1, mix.omega2, mix.delta_cx, mix.delta_cy
                    self._held = (w1, w2, dcx, dcy)
            else:  # blind descent (measurement lost): Tz and Γa = J α, mixed without the controller
                jx, jy, jz = self.airframe.J
                mix = mixer.allocate(Wrench(ol[0], jx * ol[1], jy * ol[2], jz * ol[3]))
                w1, w2, dcx, dcy = mix.omega1, mix.omega2, mix.delta_cx, mix.delta_cy
            s = sp.spool
            if s < 1.0:  # spool-up / idle: Ω_i = Ω_min + spool·(Ω_i,cmd − Ω_min)
                lo = self.airframe.omega_min
                w1 = lo + s * (w1 - lo)
                w2 = lo + s * (w2 - lo)
            c = (w1, w2, dcx, dcy)
            self._u = normalize_command(self.airframe, *c)
            self._cmd = c
        else:
            self._u = _OFF
            self._cmd = _OFF
        self._armed = bool(sp.armed)
        self._setpoint = sp
        if self.script is not None:
            # after the commander's update, as a ground-station command arriving between ticks:
            # it takes effect from the next tick (so ``t=0 arm`` sees a measurement first)
            t0 = self.t0_usec if self.t0_usec is not None else 0  # set by the first exchange
            self.script.run_due(t - t0 * 1e-6, cmdr)
        self._meas = m
        self._t = t

    # -- after the reply ----------------------------------------------------------------------
    def after_tick(self, wall_done: float, want_row: bool = True) -> Row | None:
        """Finish the tick's statistics; return its log row (ROW_COLUMNS), or None if no tick
        ran (or `want_row` is False: nobody logs it)."""
        if not self._ticked:
            return None
        self._ticked = False
        self.stats.finish(wall_done)
        return self.row() if want_row else None

    def row(self) -> Row:
        """The last tick as a row of ROW_COLUMNS (internal frame).

        Written out element by element, not with `*` unpacking: compiled, each vector is a C
        struct and each `*v` would box it into a tuple and extend a list; indexed, every value
        is boxed once, straight into the row (docs/benchmarks.md, "The scenario path").
        """
        m = self._meas
        sp = self._setpoint
        assert m is not None and sp is not None, "row() before the first tick"
        ref = sp.reference
        it = self.controller.internals
        sat = it.saturation
        st = self.stats
        mode = sp.mode
        pos, vel, eul, rate = m.pos, m.vel, m.euler, m.rates
        rp, rv, ra = ref.pos, ref.vel, ref.acc
        d1, d2, d3, d4 = it.delta1, it.delta2, it.delta3, it.delta4
        th1, th2, ed = it.theta1, it.theta2, it.eta_d
        tq, tqa, cmd, u = it.torque, it.torque_achieved, self._cmd, self._u
        return (
            self._t, m.t, pos[0], pos[1], pos[2], vel[0], vel[1], vel[2],
            eul[0], eul[1], eul[2], rate[0], rate[1], rate[2],
            rp[0], rp[1], rp[2], rv[0], rv[1], rv[2], ra[0], ra[1], ra[2], ref.yaw, ref.yaw_rate,
            d1[0], d1[1], d1[2], d2[0], d2[1], d2[2], d3[0], d3[1], d3[2], d4[0], d4[1], d4[2],
            th1[0], th1[1], th1[2], th2[0], th2[1], th2[2], ed[0], ed[1], ed[2],
            it.thrust, tq[0], tq[1], tq[2], it.thrust_achieved, tqa[0], tqa[1], tqa[2],
            cmd[0], cmd[1], cmd[2], cmd[3], u[0], u[1], u[2], u[3],
            int(sat.thrust_upper), int(sat.thrust_lower), int(sat.roll), int(sat.pitch),
            int(sat.yaw), int(it.held_last_command),
            int(self._armed), int(bool(sp.motors_on)), mode.name if isinstance(mode, Enum) else str(mode),
            st.period, st.compute, st.lateness, st.missed,
        )

    def take_events(self) -> tuple[tuple[Event, ...], tuple[int, ...]]:
        """(commander events, mission items reached) of every tick since the previous call, each
        handed over once; collecting starts with the first call."""
        self._collect = True
        ev, rc = tuple(self._events), tuple(self._reached)
        self._events.clear()
        self._reached.clear()
        return ev, rc

    @property
    def estimator(self) -> EstimatorStage:
        """The estimation stage (docs/estimation.md)."""
        return self._estimator

    @estimator.setter
    def estimator(self, est: EstimatorStage) -> None:
        self._estimator = est
        # the simulator's state sample (ODOMETRY) of each exchange is kept, for the flight log's
        # groundtruth topics only, when an estimator overwrites it (docs/logs.md); never flown on
        self._keep_truth = est.name != "truth"
        self.truth_sample = None

    # -- the last tick, read only (ground-station snapshot, controller switch, tests) -----------
    @property
    def t(self) -> float:
        """Simulated time of the last tick [s]."""
        return self._t

    @property
    def measurement(self) -> SensorInput | None:
        """The measurement the last tick flew on (None before the first tick)."""
        return self._meas

    @property
    def setpoint(self) -> Setpoint | None:
        """The commander's setpoint of the last tick (None before the first tick)."""
        return self._setpoint

    @property
    def command(self) -> tuple[float, float, float, float]:
        """The last tick's physical command (Ω1, Ω2 [rad/s], δcx, δcy [rad]); zeros when off."""
        return self._cmd

    @property
    def channels(self) -> tuple[float, float, float, float]:
        """The last tick's normalized simulator-link channels (u0…u3)."""
        return self._u

    @property
    def armed(self) -> bool:
        return self._armed

    @property
    def quit_requested(self) -> bool:
        return bool(self.script is not None and self.script.quit_requested)
