"""What ``coax-gcs traj`` and the flight summaries share without loading the curves
(`gcs_tools.trajectories` builds them on the C² path math): the trajectory kinds, their error
and the tracking statistics. Why apart: ``import gcs_tools.cli`` stays light (the parser names
the kinds, `main` catches the error).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec3 = tuple[float, float, float]
KINDS = ("circle", "figure8", "helix", "line", "csv")


class TrajectoryError(ValueError):
    """Bad trajectory options or file; str() names the option or file:line."""


@dataclass
class TrackingStats:
    """Tracking error of the vehicle against the streamed trajectory, per axis and 3-D."""

    n: int = 0
    sq: tuple[float, float, float] = (0.0, 0.0, 0.0)
    max3: float = 0.0

    def add(self, pos: Vec3, ref: Vec3) -> float:
        e = (pos[0] - ref[0], pos[1] - ref[1], pos[2] - ref[2])
        self.n += 1
        self.sq = (self.sq[0] + e[0] ** 2, self.sq[1] + e[1] ** 2, self.sq[2] + e[2] ** 2)
        d = math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2)
        self.max3 = max(self.max3, d)
        return d

    @property
    def rms_axes(self) -> Vec3:
        n = max(self.n, 1)
        return (math.sqrt(self.sq[0] / n), math.sqrt(self.sq[1] / n), math.sqrt(self.sq[2] / n))

    @property
    def rms3(self) -> float:
        n = max(self.n, 1)
        return math.sqrt(sum(self.sq) / n)
