"""Guidance: targets → C² references (ξd, ξ̇d, ξ̈d, ψd, ψ̇d, ψ̈d) within kinematic limits.

- `planner`: go-to, hold, descent plans from the reference being flown now (no jumps).
- `profiles`: the C² primitives (smooth trapezoid, quartic brake, velocity ramp, chains).
- `offboard`: the jerk-limited filter for streamed setpoints of any type_mask subset.
"""

from .offboard import OffboardFilter, OffboardTarget
from .planner import (
    Limits,
    Trajectory,
    at_rest,
    plan_brake,
    plan_descent,
    plan_goto,
    plan_hold,
    plan_line,
    plan_yaw,
    wrap_pi,
)

__all__ = [
    "Limits",
    "OffboardFilter",
    "OffboardTarget",
    "Trajectory",
    "at_rest",
    "plan_brake",
    "plan_descent",
    "plan_goto",
    "plan_hold",
    "plan_line",
    "plan_yaw",
    "wrap_pi",
]
