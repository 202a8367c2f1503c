"""The commander's side of the failsafes: it hands the supervisor (failsafe_supervisor.py, the
table's rows and their state) a snapshot every tick and applies the actions it returns (mode
change, blind descent, disarm, with the priority of the action in effect), and flies the blind
descent the measurement-loss row starts.
"""

from __future__ import annotations

import logging

from autopilot.sensors import SensorInput

from .blind import BlindConfig
from .common import SEV_CRIT, SEV_EMERG, SEV_WARN
from .failsafe import ACTION_NAMES, BLIND_RANK, SPECS, Action
from .failsafe_supervisor import END_BLIND, FailsafeAction, FailsafeSupervisor, FailsafeTick
from .geofence import FenceLimits, Geofence
from .mission import MissionItem
from .modes import FlightMode
from .state import CommanderState, Ground, Phase
from .types import CommandResult

log = logging.getLogger(__name__)


class FailsafeHostAdapter:
    """The supervisor's `FailsafeHost`: applies its actions on the commander."""

    def __init__(self, commander: FailsafeChecks) -> None:
        self.commander = commander

    def apply(self, action: FailsafeAction) -> FailsafeTick:
        return self.commander._apply_failsafe(action)

    def event(self, text: str, severity: int) -> None:
        self.commander._event(text, severity)


class FailsafeChecks(CommanderState):
    """The failsafe actions and the blind descent (the chain's first part: state.py)."""

    @property
    def failsafe(self) -> FailsafeSupervisor:
        """The failsafe rows and their state (read-only use: tests, benchmarks)."""
        return self._supervisor

    def gcs_heartbeat(self, t: float | None = None) -> None:
        """A ground station's HEARTBEAT arrived (the MAVLink layer calls this for MAV_TYPE_GCS
        senders). `t` is on the commander's clock (simulator time); None = the last tick's time.
        The GCS-loss row counts from the first one (no GCS ever seen: no GCS failsafe)."""
        self._supervisor.gcs_heartbeat(self._t if t is None else float(t))

    @property
    def fence(self) -> Geofence:
        return self._supervisor.fence

    @property
    def blind_descent(self) -> bool:
        return self._blind is not None

    def set_fence(self, items: list[MissionItem]) -> tuple[int, str]:
        """Validate and accept fence items (mission_type FENCE), replacing the old fence, or
        refuse them whole: returns (MAV_MISSION_RESULT, reason). An empty list clears it."""
        return self._supervisor.set_fence(items, self.origin, FailsafeHostAdapter(self))

    def fence_limits(self) -> FenceLimits:
        return self._supervisor.fence_limits()

    def target_violation(self, x: float, y: float, z: float) -> str | None:
        """Why a target (local NWU; NaN = that part unknown, not checked) is outside the
        geofence or its limits around home, or None if it is allowed."""
        sup = self._supervisor
        return sup.target_violation(x, y, z, sup.fence_home(self._home, self._meas))

    def attach_estimator(self, status: object) -> None:
        """The estimator's `EstimatorStatus` (autopilot.estimation): arming reads whether it is
        ready, the gps_loss / est_fault rows whether it dead-reckons or diverged."""
        self._supervisor.attach_estimator(status)

    def _fs_snapshot(self) -> FailsafeTick:
        """The snapshot now (after an action: armed, mode, blind may have changed)."""
        m = self._meas
        assert m is not None
        armed = self._armed
        return FailsafeTick(self._t, m, self._tick_fin, self._link_ok, armed,
                            armed and self._ground is Ground.AIRBORNE, self._mode, self._home,
                            self._battery, self._saturated, self._blind is not None, self._ofb_t)

    def _failsafe_tick(self, t: float, m: SensorInput) -> None:
        """Hand the supervisor this tick's snapshot (it calls `_apply_failsafe` for what is due)."""
        armed = self._armed
        snap = FailsafeTick(t, m, self._tick_fin, self._link_ok, armed,
                            armed and self._ground is Ground.AIRBORNE, self._mode, self._home,
                            self._battery, self._saturated, self._blind is not None, self._ofb_t)
        self._supervisor.tick(snap, FailsafeHostAdapter(self))

    def _apply_failsafe(self, a: FailsafeAction) -> FailsafeTick:
        """Apply a due action once, unless a stronger failsafe action is already in effect;
        return the snapshot after it (the rows after it read it)."""
        if a.key == END_BLIND:
            self._end_blind()
            return self._fs_snapshot()
        spec = SPECS[a.key]
        act = Action(a.action)
        blind = a.key == "meas_loss" and act == Action.LAND
        rank = BLIND_RANK if blind else float(act)
        if act <= Action.WARN or not self._armed:
            return self._fs_snapshot()
        title = a.legacy or spec.title[0].upper() + spec.title[1:]
        name = "blind descent" if blind else ACTION_NAMES[act]
        in_effect = self._fs_rank if (self._mode == self._fs_mode or self._blind is not None) else 0.0
        if rank <= in_effect and not a.force:
            self._event(f"{title}: {name} not applied, a failsafe {ACTION_NAMES.get(int(in_effect), 'action')} "
                        "is in effect", SEV_WARN)
            return self._fs_snapshot()
        self._event(f"{title}: {name}", spec.severity)
        if act == Action.TERMINATE:
            self._disarm(f"Flight termination: {spec.title}")  # latched by the supervisor
            return self._fs_snapshot()
        if not self.airborne:
            if a.key == "meas_loss":
                self._disarm("Disarmed: measurement lost on the ground")
            return self._fs_snapshot()
        if blind:
            self._start_blind()
        elif act == Action.LAND:
            self.land()
        elif act == Action.RETURN:
            if self._home is not None:
                self.return_to_launch()
            else:
                self.land()
        elif act == Action.HOLD:
            self._start_hold(FlightMode.HOLD)
        self._fs_rank = rank
        self._fs_mode = self._mode
        return self._fs_snapshot()

    def _start_blind(self) -> None:
        g = self.params.get_float
        last = self._supervisor.last_good
        euler = last.euler if last is not None else (0.0, 0.0, 0.0)
        vz = last.vel[2] if last is not None else 0.0
        cfg = BlindConfig(g("FS_BLIND_THR"), g("FS_BLIND_VZ"), g("LND_VZ_MAX"), g("LND_TRIG_T"))
        self._blind_ctl.start(self._t, euler, vz, cfg)
        self._blind = self._blind_ctl
        self._set_mode(FlightMode.LAND)
        self._phase = Phase.LANDING
        self._traj = None
        self._target = None
        self._climbing = False
        self._event(f"Blind descent at {100 * cfg.thr_min:.0f} % hover thrust, {cfg.vz:g} m/s", SEV_EMERG)

    def _blind_tick(self, t: float, m: SensorInput) -> tuple[float, float, float, float] | None:
        """One tick of the blind descent: its open-loop demand (None once it has landed)."""
        b = self._blind
        assert b is not None
        self._spool = 1.0
        ol: tuple[float, float, float, float] | None = b.step(t, m.gyro, m.accel, m.pressure_alt,
                                                              m.baro_fresh)
        if b.landed:
            self._blind = None
            ol = None
            self._event("Blind descent: on the ground", SEV_CRIT)
            self._disarm("Disarmed: landed blind")
        self._open_loop = ol
        return ol

    def _end_blind(self) -> None:
        """The measurement is good again for COM_MEAS_REC_T: land normally from here."""
        self._blind = None
        self._open_loop = None
        self._ref = self._ref_at_measurement(keep_motion=True)
        self._reset_once = True
        self._event("Measurement back: blind descent ends, landing", SEV_WARN)
        self.land()
        self._fs_rank = float(Action.LAND)
        self._fs_mode = self._mode

    def _blind_refusal(self, what: str) -> CommandResult | None:
        if self._blind is None:
            return None
        return CommandResult.rejected(f"{what} rejected: blind descent (measurement lost)")
