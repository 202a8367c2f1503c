"""The typed interfaces between the stages of the control loop (docs/architecture.md, "The loop").

Why Protocols: the loop (`autopilot.loop.AutopilotCore`) calls each stage once per tick and
knows nothing else of it, so a stage can be replaced (another controller, a test double, an
estimator in front of the commander) without the loop or the other stages reading its fields.

    sensors ─► estimator ─► measurement (the state sample flown on: truth or the EKF's estimate)
    measurement ─► commander (modes, guidance) ─► Setpoint
    Setpoint.reference ─► controller.update ─► Wrench wanted
      (or Setpoint.attitude ─► controller.update_attitude: the inner loop alone)
    Wrench ─► mixer.allocate ─► MixResult (actuator set-points, achieved wrench, limit flags)
    MixResult ─► controller.commit (the observers integrate what was achieved)
    MixResult ─► spool-up, normalization ─► actuator channels

After the tick, a flight script (`ScriptStage`) may act on the commander as a ground-station
command arriving between ticks would.
"""

from __future__ import annotations

from typing import Any, Protocol

from autopilot.commander.types import Setpoint
from autopilot.control.mixer import MixerSettings, MixResult
from autopilot.control.types import (
    ActuatorCommand,
    AttitudeTarget,
    ControllerInternals,
    Reference,
    Wrench,
)
from autopilot.sensors import SensorInput


class EstimatorStage(Protocol):
    """State estimation (docs/estimation.md): fills the state sample (t, pos, vel, euler, rates,
    have_state) of each exchange's `SensorInput` from what the estimator is allowed to read."""

    @property
    def name(self) -> str:
        """`EST_TYPE`'s choice (truth | ekf)."""
        ...

    status: Any  # `autopilot.estimation.EstimatorStatus`: health, test ratios, resets

    def update(self, m: SensorInput) -> SensorInput:
        """The measurement with its state sample estimated, for every new exchange (called
        before the tick, so no sensor sample is skipped when exchanges outpace the ticks)."""
        ...

    def set_land_state(self, landed: bool, armed: bool) -> None:
        """The commander's landed state and arming after each tick (`Setpoint.landed`,
        `.armed`): the EKF's ground constraints and realignment (docs/estimation.md)."""
        ...


class CommanderStage(Protocol):
    """Modes, commands, failsafes and guidance: the setpoint of each tick."""

    def update(self, t: float, measurement: SensorInput, link_ok: bool, thrust_achieved: float,
               saturated: bool) -> Setpoint:
        """The setpoint for time t, from the measurement, the simulator link's health and the
        controller's last achieved thrust and saturation (spool-up and land detection)."""
        ...


class ControllerStage(Protocol):
    """A flight controller: the wrench that tracks the reference."""

    @property
    def name(self) -> str:
        """The controller's name (`CTL_TYPE`'s choices; the flight log)."""
        ...

    internals: ControllerInternals
    mixer_settings: MixerSettings  # how the mixer stage should invert (from the gains)

    def reset(self, t: float, measurement: SensorInput) -> None: ...

    def update(self, t: float, measurement: SensorInput, reference: Reference) -> Wrench | None:
        """The wrench wanted at time t, or None to hold the last command (non-finite input)."""
        ...

    def update_attitude(self, t: float, measurement: SensorInput,
                        target: AttitudeTarget) -> Wrench | None:
        """The wrench that flies an attitude target with the inner loop (None: hold)."""
        ...

    @property
    def attitude_capable(self) -> bool:
        """Whether `update_attitude` flies (a controller with an inner attitude loop)."""
        ...

    def commit(self, mix: MixResult) -> None:
        """Advance the controller's states with what the mixer achieved of its wrench."""
        ...


class MixerStage(Protocol):
    """The control allocation: a wrench → actuator set-points within the actuator limits."""

    settings: MixerSettings

    def configure(self, settings: MixerSettings) -> None: ...

    def allocate(self, w: Wrench) -> MixResult: ...

    def hover(self) -> ActuatorCommand: ...


class ScriptStage(Protocol):
    """What runs after each tick against the commander: a flight script (`--script`) or a
    scenario's monitor. It may end the flight by setting `quit_requested`."""

    quit_requested: bool

    def run_due(self, t_rel: float, commander: Any) -> None:
        """Run what is due at `t_rel` seconds after the first exchange."""
        ...
