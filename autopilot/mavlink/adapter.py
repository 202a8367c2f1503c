"""The snapshot provider for the real autopilot: AutopilotCore + Commander → VehicleSnapshot.

Why a separate adapter: the services only know ``VehicleSnapshot``; this is the one place that
knows where the loop keeps the last measurement, setpoint, actuator command and tick statistics.
It may be called less often than the loop ticks (``GcsServices`` polls at most every
``POLL_PERIOD_S``): every commander event and mission-item-reached since the previous call is
handed over exactly once (`AutopilotCore.take_events`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import development as mavlink

from autopilot.commander.modes import FlightMode, custom_mode
from autopilot.control.types import ActuatorCommand
from autopilot.geo import GeoOrigin

from .vehicle import HomePosition, VehicleSnapshot

if TYPE_CHECKING:
    from autopilot.commander.commander import Commander
    from autopilot.estimation.status import EstimatorStatus
    from autopilot.loop import AutopilotCore

M = mavlink
PREARM_PERIOD_S = 0.5  # arming checks are re-evaluated at most this often (simulated time)


def estimator_unhealthy_bits(es: EstimatorStatus) -> int:
    """SYS_STATUS health bits the EKF's status clears (docs/estimation.md, "Health"): AHRS until
    the attitude is aligned; GPS until the estimator fuses a usable fix (MAVSDK reads this bit as
    its global and local position health); the magnetometer and the barometer until their first
    sample; all of them when the estimate diverged."""
    ok = es.initialised and not es.diverged
    bits = 0
    if not (ok and es.aligned):
        bits |= M.MAV_SYS_STATUS_AHRS
    if not (ok and es.aligned and es.gps_ok and es.gps_fusing):
        bits |= M.MAV_SYS_STATUS_SENSOR_GPS
    if not (ok and es.mag_ok):
        bits |= M.MAV_SYS_STATUS_SENSOR_3D_MAG
    if not (ok and es.baro_ok):
        bits |= M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    return bits


class CoreSnapshotSource:
    """Callable returning the current VehicleSnapshot (one object, updated in place)."""

    def __init__(self, core: AutopilotCore, commander: Commander,
                 origin: tuple[float, float, float], stale_after: float = 0.1) -> None:
        self.core = core
        self.commander = commander
        self.stale_after = stale_after
        self.snap = VehicleSnapshot(origin=(origin[0], origin[1], origin[2]))
        self._prearm_t = -math.inf
        self._provisional = False
        self._origin = GeoOrigin(*origin)

    def __call__(self) -> VehicleSnapshot:
        s = self.snap
        core = self.core
        m = core.measurement
        sp = core.setpoint
        s.events, s.reached = core.take_events()
        if m is None or sp is None:
            return s
        s.t = core.t
        s.pos, s.vel, s.euler, s.rates = m.pos, m.vel, m.euler, m.rates
        s.valid = bool(getattr(m, "have_state", True)) and (core.t - m.t) <= self.stale_after
        s.imu = m
        s.mag_samples, s.baro_samples = core.mag_samples, core.baro_samples
        est = getattr(core, "estimator", None)
        est_bits = 0
        position_ready = True  # truth: the full state is always "aligned"
        if est is not None and est.name != "truth":
            s.gps, s.estimator = m, est.status
            es = est.status
            est_bits = estimator_unhealthy_bits(es)
            ev_ready = es.initialised and es.aligned and not es.diverged and es.ev_pos_fusing
            position_ready = not est_bits & M.MAV_SYS_STATUS_SENSOR_GPS or ev_ready
            s.position_valid = (es.initialised and es.aligned and not es.diverged
                                and (es.gps_fusing or es.ev_pos_fusing or es.dead_reckoning))
        st = self.commander.status()
        s.armed = st.armed
        cm = custom_mode(st.mode)
        s.custom_mode = cm
        s.intended_custom_mode = cm
        s.landed_state = st.landed_state.value
        s.failsafe = bool(st.failsafes)
        s.system_status = st.system_status
        s.unhealthy_bits = st.unhealthy_bits | est_bits
        if st.home is not None and st.home_global is not None:
            h = s.home
            if h is None or h.local != st.home or self._provisional:
                s.home = HomePosition(*st.home_global, local=st.home)
                self._provisional = False
        elif s.valid and not st.armed and position_ready:
            # No home yet (the commander sets it at arming): publish the current position as
            # the provisional home, as PX4 does once its global position is valid (on the EKF:
            # aligned and fusing GPS), so ground stations that wait for HOME_POSITION before
            # arming (MAVSDK's health checks) can proceed.
            h = s.home
            if h is None or not self._provisional or _dist(h.local, m.pos) > 0.1:
                self._provisional = True
                x, y, z = m.pos
                s.home = HomePosition(*self._origin.to_global(x, y, z), local=(x, y, z))
        else:
            s.home = None
        n = st.mission_count
        s.mission_total = n
        s.mission_seq = st.mission_current
        if n == 0:
            s.mission_state = M.MISSION_STATE_NO_MISSION
        elif st.mission_finished:
            s.mission_state = M.MISSION_STATE_COMPLETE
        elif st.mode is FlightMode.MISSION and st.armed:
            s.mission_state = M.MISSION_STATE_ACTIVE
        elif st.mission_paused:
            s.mission_state = M.MISSION_STATE_PAUSED
        else:
            s.mission_state = M.MISSION_STATE_NOT_STARTED
        c = core.command
        s.actuators = ActuatorCommand(*c)
        s.actuators_norm = core.channels
        s.internals = self.core.controller.internals
        stats = core.stats
        s.tick_period = stats.period if stats.period == stats.period else 0.0
        s.tick_compute = stats.compute if stats.compute == stats.compute else 0.0
        s.tick_late = stats.lateness if stats.lateness == stats.lateness else 0.0
        s.tick_missed = stats.missed
        s.tick_stats = stats
        s.battery_voltage = getattr(m, "battery_voltage", math.nan)
        s.battery_current = getattr(m, "battery_current", math.nan)
        s.battery_consumed_mah = getattr(m, "battery_consumed_mah", math.nan)
        s.battery_remaining = getattr(m, "battery_remaining", math.nan)
        if s.t - self._prearm_t >= PREARM_PERIOD_S or s.t < self._prearm_t:
            self._prearm_t = s.t
            s.prearm_ok = not st.armed and not self.commander.arming_refusals()
        return s


def _dist(a: Sequence[float], b: Sequence[float]) -> float:
    return math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2)
