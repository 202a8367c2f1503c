"""Controllers by name: `make_controller(name, airframe, gains)` and `CONTROLLER_NAMES`."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .adaptive import AdaptiveController
from .airframe import AirframeModel
from .backstepping import BacksteppingController
from .base import Controller
from .eso import EsoController
from .ftdo import FtdoController
from .pid import PidController

_CLASSES: dict[str, type[Controller]] = {
    "ftdo": FtdoController,  # the paper: backstepping + FTDO (cases b, c)
    "none": BacksteppingController,  # backstepping, ϑ = 0 (case a)
    "eso": EsoController,  # backstepping + linear ESO (ref. [1])
    "adaptive": AdaptiveController,  # adaptive backstepping (ref. [24])
    "pid": PidController,  # cascaded PID (PX4/ArduPilot structure)
}
CONTROLLER_NAMES: tuple[str, ...] = tuple(_CLASSES)


def make_controller(name: str, airframe: AirframeModel,
                    gains: Mapping[str, Any] | str | Path | None = None) -> Controller:
    """Build a controller; `gains` (dict or YAML path) overrides the packaged defaults."""
    try:
        cls = _CLASSES[name]
    except KeyError:
        raise ValueError(f"unknown controller {name!r}; choose one of {CONTROLLER_NAMES}") from None
    return cls(airframe, gains)


def attitude_capable(name: str) -> bool:
    """Whether controller `name` flies an `AttitudeTarget` (has an inner attitude loop)."""
    cls = _CLASSES.get(name)
    return cls is not None and cls.attitude_capable
