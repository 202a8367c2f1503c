"""The closed loop in one process with a per-tick hook: the simulator core (1 kHz physics) and
the autopilot core (500 Hz) exchanging the real simulator-link datagrams, the vehicle starting on
the ground. The commander, failsafe, fence and tick-equivalence tests drive it."""

from __future__ import annotations

from autopilot.app import DEFAULT_HOME, build_autopilot
from autopilot.commander import FlightMode
from autopilot.sensors import SensorInput
from simlink.actuation import ActuatorEncoder
from simlink.measurement import MeasurementDecoder
from support.ideal_plant import ORIGIN, rel_item  # noqa: F401  (re-exported: one mission helper)
from vehicle_sim.server import DEFAULT_EXCHANGE_HZ, SimLinkCore
from vehicle_sim.sim_config import load_config, load_sim_config
from vehicle_sim.simulator import Simulator

__all__ = ["ORIGIN", "Flight", "rel_item"]


class Flight:
    """Lockstep loop like sitl_tools.inprocess, with a hook to drive the commander per tick."""

    def __init__(self, scenario: dict | None = None, estimator: str = "truth",
                 corrupt_state: bool = False, params: dict | None = None) -> None:
        self.sim = Simulator(load_config(scenario) if scenario else load_sim_config(None, None))
        self.core = SimLinkCore(self.sim, DEFAULT_EXCHANGE_HZ, 1, DEFAULT_HOME[2])
        self.parts = build_autopilot(None, "ftdo", None, 500.0, None, speed=0.0, home=DEFAULT_HOME,
                                     estimator=estimator)
        self.corrupt_state = corrupt_state  # overwrite the decoded ODOMETRY fields every exchange
        if params:  # EKF2_* values the estimator is built with (rebuilt as build_autopilot does)
            self._rebuild_estimator(params)
        self.cmdr = self.parts.commander
        self.ap = self.parts.core
        self.dec = MeasurementDecoder(SensorInput)
        self.enc = ActuatorEncoder(1)
        self.data = self.core.measurement(force_state=True)
        self.t = 0.0
        self.rows: list[tuple] = []  # (t, pos, ref.pos, ref.vel, ref.acc, mode, landed, armed)
        self.events: list[str] = []
        self.reached: list[int] = []

    def _rebuild_estimator(self, params: dict) -> None:
        from autopilot.estimation import make_estimator
        from autopilot.estimation.params import EST_NAMES
        from autopilot.estimation.reset_blend import ResetBlender
        from autopilot.geo import GeoOrigin

        reg = self.parts.registry
        for k, v in params.items():
            reg.set(k, v)
        core = self.parts.core
        core.estimator = make_estimator(EST_NAMES[int(reg.get("EST_TYPE"))], reg, GeoOrigin(*DEFAULT_HOME))
        if core.estimator.name != "truth":
            self.parts.commander.attach_estimator(core.estimator.status)
            core.reset_blender = ResetBlender(core.estimator.status, reg.get_float("COM_RST_BLEND_T"))

    def run(self, seconds: float, each=None) -> None:
        t_end = self.t + seconds
        while self.t < t_end - 1e-9:
            m = self.dec.decode(self.data)
            if self.corrupt_state:
                k = m.time_usec * 1e-6
                m.pos, m.vel, m.euler, m.rates = (k, -k, 9.0), (3.0, 2.0, 1.0), (0.5, -0.5, k), (1.0, 1.0, 1.0)
            u0, u1, u2, u3, armed = self.ap.on_measurement(m, 0.0)
            ctl = self.enc.encode(m.time_usec, u0, u1, u2, u3, armed)
            if self.ap.after_tick(0.0) is not None:
                sp = self.ap.setpoint
                self.t = m.time_usec * 1e-6
                self.rows.append((self.t, self.sim.pos, sp.reference.pos, sp.reference.vel,
                                  sp.reference.acc, sp.mode, self.cmdr.landed_state, sp.armed))
                self.events += [e.text for e in sp.events]
                self.reached += sp.reached
                if each is not None:
                    each(self)
            self.data = self.core.exchange(ctl)
            assert self.data is not None

    def until(self, cond, timeout: float) -> None:
        t0 = self.t
        while not cond():
            assert self.t - t0 < timeout, f"timeout; last events {self.events[-6:]}"
            self.run(0.1)

    def take_off(self, alt: float = 2.0, wait: float = 0.2) -> None:
        """Arm after `wait` seconds (the EKF aligns in ≈ 1.5 s), take off, reach Hold."""
        self.run(wait)
        assert self.cmdr.arm().accepted
        assert self.cmdr.takeoff(alt).accepted
        self.until(lambda: self.cmdr.mode is FlightMode.HOLD, 20.0)
