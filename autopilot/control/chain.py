"""One tick of the control stages: controller → mixer → controller (the achieved wrench).

Why a function of its own: the loop, the closed-loop tests and the benchmarks all run this
sequence, and it must be the same sequence everywhere (the observers integrate what the mixer
achieved, not what the controller wished).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .base import Controller
from .mixer import Mixer, MixResult
from .types import AttitudeTarget, Reference

if TYPE_CHECKING:  # the stage interfaces; the control core does not import them at run time
    from autopilot.stages import ControllerStage, MixerStage


def control_tick(controller: ControllerStage, mixer: MixerStage, t: float,
                 measurement: Any, reference: Reference) -> MixResult | None:
    """The mixer's result for this tick, or None when the controller holds (non-finite input).

    `measurement` is the loop's `SensorInput` or a `Measurement` (the state sample's fields).
    """
    if isinstance(controller, Controller) and isinstance(mixer, Mixer):
        # this package's stages (every flight): compiled, these are direct native calls; a
        # call through the Protocols below is a Python call (its arguments boxed)
        return _native_tick(controller, mixer, t, measurement, reference)
    wrench = controller.update(t, measurement, reference)  # the wrench wanted
    if wrench is None:
        return None
    mix = mixer.allocate(wrench)  # what the actuators can achieve of it
    controller.commit(mix)  # the observers integrate the achieved wrench
    return mix


def _native_tick(controller: Controller, mixer: Mixer, t: float, measurement: Any,
                 reference: Reference) -> MixResult | None:
    """`control_tick` on the concrete classes: the same three calls."""
    wrench = controller.update(t, measurement, reference)
    if wrench is None:
        return None
    mix = mixer.allocate(wrench)
    controller.commit(mix)
    return mix


def attitude_tick(controller: ControllerStage, mixer: MixerStage, t: float, measurement: Any,
                  target: AttitudeTarget) -> MixResult | None:
    """`control_tick` on an attitude target (the controller's inner loop only,
    `Controller.update_attitude`): the same three steps, None when the controller holds."""
    if isinstance(controller, Controller) and isinstance(mixer, Mixer):
        wrench = controller.update_attitude(t, measurement, target)
        if wrench is None:
            return None
        mix = mixer.allocate(wrench)
        controller.commit(mix)
        return mix
    wrench = controller.update_attitude(t, measurement, target)
    if wrench is None:
        return None
    mix = mixer.allocate(wrench)
    controller.commit(mix)
    return mix
