"""The `truth` estimator: the simulator's state sample passed through unchanged (the paper's
full-state assumption; docs/estimation.md).

Why a stage at all: the loop always calls its estimator, so `truth` and `ekf` are chosen by a
parameter, not by code paths; returning the very same object keeps truth flights bit-identical.
"""

from __future__ import annotations

from autopilot.estimation.status import EstimatorStatus
from autopilot.sensors import SensorInput


class TruthEstimator:
    name = "truth"

    def __init__(self) -> None:
        # the full state is "aligned" and "aided" by definition (arming and health read this)
        self.status = EstimatorStatus(initialised=True, aligned=True, gps_ok=True, gps_fusing=True,
                                      mag_ok=True, baro_ok=True)

    def update(self, m: SensorInput) -> SensorInput:
        return m

    def set_land_state(self, landed: bool, armed: bool) -> None:
        """The full state needs no ground constraints."""
