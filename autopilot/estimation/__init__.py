"""State estimation: the loop stage that turns a `SensorInput` into the state sample the
commander and the controller fly on (docs/estimation.md).

`truth` passes the simulator's full state through (the paper's assumption); `ekf` estimates it
from the IMU, GPS, barometer and magnetometer (`autopilot.estimation.ekf`).
"""

from __future__ import annotations

from autopilot.estimation.ekf import EkfEstimator, EstimatorStatus
from autopilot.estimation.params import (
    EST_EKF,
    EST_NAMES,
    EST_TRUTH,
    EkfSettings,
    define_estimator_params,
)
from autopilot.estimation.truth import TruthEstimator
from autopilot.geo import GeoOrigin
from autopilot.params import ParamRegistry

__all__ = ["EkfEstimator", "EstimatorStatus", "TruthEstimator", "make_estimator",
           "define_estimator_params", "estimator_index", "EST_NAMES", "ESTIMATORS"]

ESTIMATORS = tuple(EST_NAMES.values())


def estimator_index(kind: str) -> int:
    """EST_TYPE's value of an estimator name."""
    for k, v in EST_NAMES.items():
        if v == kind:
            return k
    raise ValueError(f"estimator {kind!r}: expected one of {', '.join(ESTIMATORS)}")


def make_estimator(kind: str, registry: ParamRegistry, origin: GeoOrigin) -> TruthEstimator | EkfEstimator:
    """The estimator named `kind` (truth | ekf), built from the registry's EKF2_* values. The
    EKF reads them again when it starts (its first IMU sample): the values a parameter store
    loaded meanwhile are the ones it flies with (docs/estimation.md, "Parameters at start")."""
    if kind == EST_NAMES[EST_TRUTH]:
        return TruthEstimator()
    if kind == EST_NAMES[EST_EKF]:
        return EkfEstimator(EkfSettings.from_registry(registry), origin,
                            lambda: EkfSettings.from_registry(registry))
    raise ValueError(f"estimator {kind!r}: expected one of {', '.join(ESTIMATORS)}")
