"""Baseline `eso`: backstepping + linear extended-state observers (the paper's ref. [1]).

Same backstepping law as the paper; ϑ1, ϑ2 come from a linear ESO per channel in bandwidth
form (β1 = 2ω0, β2 = ω0², see `observers.LinearESO`) instead of the FTDO.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

from .backstepping import BACKSTEPPING_GAINS, BacksteppingController
from .gains import GainField, GainValue, vec3
from .observers import LinearESO

ESO_GAINS: tuple[GainField, ...] = BACKSTEPPING_GAINS + (
    GainField("eso_w_trans", 3, 0.0, 1e3, "translational ESO bandwidth ω0 [rad/s]",
              lo_open=True),
    GainField("eso_w_rot", 3, 0.0, 1e3, "rotational ESO bandwidth ω0 [rad/s]", lo_open=True),
)


class EsoController(BacksteppingController):
    name: ClassVar[str] = "eso"
    schema: ClassVar[tuple[GainField, ...]] = ESO_GAINS

    def _make_observers(self, g: Mapping[str, GainValue]) -> tuple[LinearESO, LinearESO]:
        return LinearESO(vec3(g, "eso_w_trans")), LinearESO(vec3(g, "eso_w_rot"))

    def _update_observer_gains(self, g: Mapping[str, GainValue]) -> None:
        obs_t, obs_r = self.obs_t, self.obs_r
        assert isinstance(obs_t, LinearESO) and isinstance(obs_r, LinearESO)  # from _make_observers
        obs_t.set_gains(vec3(g, "eso_w_trans"))
        obs_r.set_gains(vec3(g, "eso_w_rot"))
