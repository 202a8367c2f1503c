"""The failsafe supervisor's rows driven alone (tests/unit/test_failsafe_supervisor.py,
test_descend.py): a recording host, a parameter registry with the commander's and the
estimator's parameters, snapshots, and a stand-in for the estimator's status."""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.commander.failsafe_supervisor import FailsafeAction, FailsafeSupervisor, FailsafeTick
from autopilot.commander.modes import FlightMode
from autopilot.commander.parameters import define_commander_params
from autopilot.estimation.params import define_estimator_params
from autopilot.params import ParamRegistry
from autopilot.sensors import SensorInput


class Host:
    """Records the actions and events; an action may change what the next rows see."""

    def __init__(self, after=None) -> None:
        self.actions: list[FailsafeAction] = []
        self.events: list[tuple[str, int]] = []
        self.after = after  # action -> FailsafeTick (None: the snapshot given to tick)
        self.snap: FailsafeTick | None = None

    def apply(self, action: FailsafeAction) -> FailsafeTick:
        self.actions.append(action)
        if self.after is not None:
            return self.after(action)
        assert self.snap is not None
        return self.snap

    def event(self, text: str, severity: int) -> None:
        self.events.append((text, severity))


def make_sup(**params: float) -> FailsafeSupervisor:
    reg = ParamRegistry()
    define_commander_params(reg)
    define_estimator_params(reg)  # the estimator rows' parameters (COM_GPS_LOSS_T, ...)
    sup = FailsafeSupervisor(reg)
    for k, v in params.items():
        reg.set(k, v)
    return sup


def snap(t: float, *, meas: SensorInput | None = None, armed: bool = True, flying: bool = True,
          mode: FlightMode = FlightMode.HOLD, home=(0.0, 0.0, 0.0), battery: float = math.nan,
          saturated: bool = False, blind: bool = False, ofb_t: float = -math.inf,
          link_ok: bool = True) -> FailsafeTick:
    m = meas if meas is not None else SensorInput(t=t, pos=(0.0, 0.0, 2.0))
    return FailsafeTick(t, m, None, link_ok, armed, flying, mode, home, battery, saturated, blind, ofb_t)


def run(sup: FailsafeSupervisor, host: Host, t0: float, t1: float, dt: float = 0.01, **kw) -> None:
    n = int(round((t1 - t0) / dt))
    for i in range(n + 1):
        t = t0 + i * dt
        s = snap(t, **kw)
        host.snap = s
        sup.tick(s, host)


@dataclass
class FakeEst:
    sensor_faults: tuple[str, ...] = ()
    dead_reckoning: bool = False
    diverged: bool = False
    aiding_lost_s: float = 0.0
    faults: int = 0  # the innovation faults' bits (autopilot.estimation.faults)
    gsf_reset_count: int = 0  # the emergency yaw resets (autopilot/estimation/emergency_yaw.py)
    gsf_reset_text: str = ""
