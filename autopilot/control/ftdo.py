"""The paper's controller: backstepping + translational FTDO (ϑ1) + rotational FTDO (ϑ2).

Gains (Table 2 by default, `autopilot/data/gains_ftdo.yaml`): K1..K4, λ0, λ1 (translational
FTDO), λ2, λ3 (rotational FTDO), σ1 with σ2 = 2σ1 − 1; plus the command-filter ωn, ζ.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

from .backstepping import BACKSTEPPING_GAINS, BacksteppingController
from .gains import GainField, GainValue, scalar, vec3
from .observers import FTDO

FTDO_GAINS: tuple[GainField, ...] = BACKSTEPPING_GAINS + (
    GainField("lambda0", 3, 0.0, 1e4, "FTDO-1 gain λ0 on sig^σ1(δ̃2)", lo_open=True),
    GainField("lambda1", 3, 0.0, 1e4, "FTDO-1 gain λ1 on the integral I1", lo_open=True),
    GainField("lambda2", 3, 0.0, 1e4, "FTDO-2 gain λ2 on sig^σ1(δ̃4)", lo_open=True),
    GainField("lambda3", 3, 0.0, 1e4, "FTDO-2 gain λ3 on the integral I2", lo_open=True),
    GainField("sigma1", 1, 0.5, 1.0, "FTDO exponent σ1 ∈ [½, 1] (σ2 = 2σ1 − 1)"),
)


class FtdoController(BacksteppingController):
    """Backstepping + FTDO (15) and (47): the paper's controller (cases b, c)."""

    name: ClassVar[str] = "ftdo"
    schema: ClassVar[tuple[GainField, ...]] = FTDO_GAINS

    def _make_observers(self, g: Mapping[str, GainValue]) -> tuple[FTDO, FTDO]:
        s1 = scalar(g, "sigma1")
        return (FTDO(vec3(g, "lambda0"), vec3(g, "lambda1"), s1),
                FTDO(vec3(g, "lambda2"), vec3(g, "lambda3"), s1))

    def _update_observer_gains(self, g: Mapping[str, GainValue]) -> None:
        obs_t, obs_r = self.obs_t, self.obs_r
        assert isinstance(obs_t, FTDO) and isinstance(obs_r, FTDO)  # from _make_observers
        s1 = scalar(g, "sigma1")
        obs_t.set_gains(vec3(g, "lambda0"), vec3(g, "lambda1"), s1)
        obs_r.set_gains(vec3(g, "lambda2"), vec3(g, "lambda3"), s1)
