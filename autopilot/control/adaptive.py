"""Baseline `adaptive`: backstepping + Lyapunov-based adaptive disturbance estimates.

Reconstruction of the adaptive backstepping of Drouot, Richard & Boutayeb (Control Eng.
Practice 25, 2014), the paper's comparison [24] (its text is not available here; this is our
reading of "a Lyapunov-based adaptive identifier of F_ext and M_ext"):

Translational loop. With δ̇1 = −K1 δ1 + δ2 and, under μξ = Ψ1 − ϑ̂1 − δ1 − K2 δ2,
δ̇2 = −δ1 − K2 δ2 + (F̄ext − ϑ̂1), take

    V = ½‖δ1‖² + ½‖δ2‖² + ½ Σ_i (F̄ext,i − ϑ̂1,i)²/γt,i .

For a constant F̄ext, V̇ = −δ1ᵀK1δ1 − δ2ᵀK2δ2 + Σ (F̄ − ϑ̂1)_i (δ2,i − ϑ̂̇1,i/γt,i), so the update

    ϑ̂̇1 = γt ∘ (δ2 − ε ϑ̂1)     (ε = 0: V̇ ≤ 0 and δ → 0 by LaSalle)

Attitude loop, the same with δ4, Γ̄ext, ϑ̂2, γr. The leakage ε (σ-modification) and the
projection |ϑ̂_i| ≤ ϑ_max make the estimate bounded for a time-varying disturbance, noise and
saturation (which also freezes the update of the saturated axis). Unlike the FTDO, the estimate
is driven by the tracking error, so it is asymptotic, not finite-time.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

from .backstepping import BACKSTEPPING_GAINS, BacksteppingController
from .gains import GainField, GainValue, scalar, vec3
from .observers import AdaptiveEstimator

ADAPTIVE_GAINS: tuple[GainField, ...] = BACKSTEPPING_GAINS + (
    GainField("adapt_g_trans", 3, 0.0, 1e4, "translational adaptation gain γt", lo_open=True),
    GainField("adapt_g_rot", 3, 0.0, 1e4, "rotational adaptation gain γr", lo_open=True),
    GainField("adapt_leak", 1, 0.0, 100.0, "leakage ε (σ-modification) [1/s·γ⁻¹]"),
    GainField("adapt_max_trans", 1, 0.0, 1e3, "bound on |ϑ̂1,i| [m/s²]", lo_open=True),
    GainField("adapt_max_rot", 1, 0.0, 1e4, "bound on |ϑ̂2,i| [rad/s²]", lo_open=True),
)


class AdaptiveController(BacksteppingController):
    name: ClassVar[str] = "adaptive"
    schema: ClassVar[tuple[GainField, ...]] = ADAPTIVE_GAINS

    def _make_observers(
            self, g: Mapping[str, GainValue]) -> tuple[AdaptiveEstimator, AdaptiveEstimator]:
        leak = scalar(g, "adapt_leak")
        return (AdaptiveEstimator(vec3(g, "adapt_g_trans"), leak, scalar(g, "adapt_max_trans")),
                AdaptiveEstimator(vec3(g, "adapt_g_rot"), leak, scalar(g, "adapt_max_rot")))

    def _update_observer_gains(self, g: Mapping[str, GainValue]) -> None:
        obs_t, obs_r = self.obs_t, self.obs_r
        assert isinstance(obs_t, AdaptiveEstimator) and isinstance(obs_r, AdaptiveEstimator)  # from _make_observers
        leak = scalar(g, "adapt_leak")
        obs_t.set_gains(vec3(g, "adapt_g_trans"), leak, scalar(g, "adapt_max_trans"))
        obs_r.set_gains(vec3(g, "adapt_g_rot"), leak, scalar(g, "adapt_max_rot"))
