"""N worlds of the coaxial vehicle stepped at once as numpy arrays (docs/batch.md).

`BatchPlant` is the simulator's plant (actuators → rotor wrench → disturbances → rigid body RK4,
ground contact, battery) for N worlds; `BatchController` the backstepping controllers (FTDO, none, ESO,
adaptive) and the PID baseline with the mixer. Both are built from the scalar objects'
configurations (`Simulator`, `make_controller`), and tests/unit/test_batch_equality.py flies world
k beside the scalar core to keep the two forms equal. Importing the package registers the
Gymnasium environments `coaxpilot/Hover-v0`, `Waypoints-v0`, `Track-v0` (`coaxbatch.gym_env`) when gymnasium is installed.
"""

from __future__ import annotations

from .control import BatchController, BatchReference  # noqa: I001
from .plant import BatchPlant

__all__ = ["BatchController", "BatchPlant", "BatchReference"]

try:  # the Gymnasium environments (optional extra `gym`)
    import gymnasium as _gym  # noqa: F401
except ImportError:  # pragma: no cover
    pass
else:
    from .gym_env import register as _register

    _register()
