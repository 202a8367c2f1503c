"""A `ModeHost` for the mode unit tests (tests/unit/test_modes_*.py): the parameters, home, a
measurement that follows the reference, events and reached items recorded — no `Commander`.

`fly(mode, t0, t1)` ticks a mode as the commander's airborne tick does (update, handover,
reference), with the measurement put on the reference (a perfect vehicle).
"""

from __future__ import annotations

from autopilot.commander.common import SEV_INFO, Vec3
from autopilot.commander.failsafe import define_failsafe_params
from autopilot.commander.manual_input import ManualInput
from autopilot.commander.mission import FrameContext
from autopilot.commander.mode_base import Mode, ModeTick
from autopilot.commander.modes import FlightMode
from autopilot.commander.parameters import define_commander_params
from autopilot.commander.settings import SpeedSettings
from autopilot.control.types import Reference
from autopilot.guidance import Limits
from autopilot.params import ParamRegistry
from autopilot.sensors import SensorInput


class FakeHost:
    def __init__(self, home: Vec3 | None = (0.0, 0.0, 0.0), airborne: bool = True) -> None:
        self._params = ParamRegistry()
        define_commander_params(self._params)
        define_failsafe_params(self._params)  # GF_MAX_VER_DIST, FS_BLIND_* (the supervisor defines them)
        self._home = home
        self._airborne = airborne
        self.speeds = SpeedSettings()
        self.meas_now: SensorInput | None = SensorInput(t=0.0, pos=(0.0, 0.0, 2.0))
        self.events: list[str] = []
        self.reached: list[int] = []
        self.landings = 0
        self.fence_ceiling: float | None = None  # z above which target_violation refuses
        self.stick_input: ManualInput | None = None  # what `sticks()` answers (None: no sticks)

    @property
    def params(self) -> ParamRegistry:
        return self._params

    @property
    def home(self) -> Vec3 | None:
        return self._home

    @property
    def meas(self) -> SensorInput | None:
        return self.meas_now

    @property
    def airborne(self) -> bool:
        return self._airborne

    def event(self, text: str, severity: int = SEV_INFO) -> None:
        self.events.append(text)

    def limits(self, climb: float | None = None, descent: float | None = None) -> Limits:
        return self.speeds.limits(self._params, climb, descent)

    def height(self) -> float:
        m = self.meas_now
        return 0.0 if m is None else m.pos[2] - (self._home[2] if self._home else 0.0)

    def landing_started(self) -> None:
        self.landings += 1

    def reached_item(self, seq: int) -> None:
        self.reached.append(seq)

    def set_speed(self, speed: float, speed_type: int) -> None:
        said: list[tuple[str, int]] = []
        self.speeds.change(self._params, speed, speed_type, said)
        self.events.extend(t for t, _ in said)

    def target_violation(self, x: float, y: float, z: float) -> str | None:
        if self.fence_ceiling is not None and z > self.fence_ceiling:
            return f"above {self.fence_ceiling} m"
        return None

    def frame_ctx(self) -> FrameContext:
        return FrameContext(None, self._home or (0.0, 0.0, 0.0), 0.0)

    def sticks(self) -> ManualInput | None:
        return self.stick_input

    def liftoff_z_for(self, alt_rel: float | None) -> float:
        alt = self._params.get_float("MIS_TAKEOFF_ALT") if alt_rel is None else alt_rel
        return (self._home[2] if self._home else 0.0) + alt


def hover_ref(z: float = 2.0) -> Reference:
    return Reference((0.0, 0.0, z), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 0.0, 0.0)


def fly(mode: Mode, host: FakeHost, t0: float, t1: float, ref: Reference, dt: float = 0.02,
        until=None) -> tuple[float, Reference, FlightMode | None]:
    """Tick `mode` from t0 to t1 (or until `until(mode)`): returns (t, reference, handover)."""
    t = t0
    while t < t1:
        t = round(t + dt, 9)
        host.meas_now = SensorInput(t=t, pos=ref.pos, vel=ref.vel)
        out = mode.update(ModeTick(t, host.meas_now, ref, False))
        nxt = mode.take_handover()
        if nxt is not None:
            return t, ref, nxt
        if out is not None:
            ref = out
        if until is not None and until(mode):
            break
    return t, ref, None
