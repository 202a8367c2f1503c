"""What flies a scenario tick by tick: its commander (the scenario's reference) and its monitor.

Why a module of their own: both run every control tick of every scenario flight, so they are
typed strictly and compiled with the loop they sit in (setup.py; docs/benchmarks.md, "The
scenario path"); `sitl_tools.scenario_pilot` builds them into the autopilot core.
"""

from __future__ import annotations

import logging
import math
from typing import Any, Protocol

from autopilot.commander.types import Setpoint
from autopilot.control.types import Reference

log = logging.getLogger("coax-scenario-pilot")

#: the flight log's `mode` column while a scenario flies
SCENARIO_MODE = "SCENARIO"


class ReferenceSource(Protocol):
    """A scenario's reference (`gcs_tools.references`): a C² sample at absolute time t."""

    def sample(self, t: float) -> Reference: ...


class ScenarioCommander:
    """Armed, motors on, full spool from the first tick; the reference is the scenario's.

    The controller is reset on the first tick only (observers start at ϑ(0) = 0 with
    δ̂2(0) = δ2(0), δ̂4(0) = δ4(0), docs/controller.md#the-two-ftdos), never again: the vehicle
    never sits on the ground.
    """

    def __init__(self, reference: ReferenceSource) -> None:
        self.reference = reference
        self._first = True
        self.last_reference = Reference()
        self.last_meas: Any = None

    def update(self, t: float, meas: Any, link_ok: bool = True, *_: Any) -> Setpoint:
        """One tick (the commander's signature; thrust and saturation feedback are not needed)."""
        ref = self.reference.sample(t)
        self.last_reference = ref
        self.last_meas = meas
        first = self._first
        self._first = False
        return Setpoint(reference=ref, armed=True, motors_on=True, spool=1.0,
                        reset_controller=first, mode=SCENARIO_MODE)


class ScenarioMonitor:
    """Ends the flight (``quit``) on divergence judged from the measurement, as a pilot would.

    It sits in the loop's script slot (`run_due`, `quit_requested`).
    """

    def __init__(self, commander: ScenarioCommander, divergence_m: float,
                 tilt_limit: float) -> None:
        self.commander = commander
        self.divergence_m = divergence_m
        self.tilt_limit = tilt_limit
        self.quit_requested = False
        self.reason = ""
        self.t_stop: float | None = None

    def run_due(self, t_rel: float, commander: Any) -> None:
        meas = self.commander.last_meas
        if meas is None:
            return
        rp = self.commander.last_reference.pos
        p: tuple[float, float, float] = meas.pos
        e: tuple[float, float, float] = meas.euler
        ex, ey, ez = p[0] - rp[0], p[1] - rp[1], p[2] - rp[2]
        err = math.sqrt(ex * ex + ey * ey + ez * ez)
        tilt = math.acos(max(-1.0, min(1.0, math.cos(e[0]) * math.cos(e[1]))))
        if not math.isfinite(err) or err > self.divergence_m:
            self._stop(t_rel, f"position error {err:.3g} m > {self.divergence_m:g} m")
        elif tilt > self.tilt_limit:
            self._stop(t_rel, f"tilt {tilt:.3g} rad > {self.tilt_limit:g} rad")

    def _stop(self, t: float, why: str) -> None:
        self.quit_requested = True
        self.reason = why
        self.t_stop = t
        log.warning("scenario: diverged at t=%.3f s: %s", t, why)


__all__ = ["SCENARIO_MODE", "ReferenceSource", "ScenarioCommander", "ScenarioMonitor"]
