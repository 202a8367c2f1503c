"""`coaxpilot/Hover-v0`: a Gymnasium environment of one vehicle on the scalar core (docs/batch.md#gymnasium).

The task: hold a hover point (0, 0, 5 m) from a perturbed start, under the scenario's
disturbances (default: the paper's force and moment profiles, a wind and a Dryden gust). One
env step is 10 ms (10 physics steps at 1 kHz). Actions, by `action_mode`:

- ``rotor``: Box(−1, 1, (4,)): Ω1, Ω2 as (a + 1)/2 of Ω_max, δcx, δcy as a·δ_max — the
  simulator link's normalized command (`Simulator.step_normalized`), held for the env step;
- ``position``: Box(−1, 1, (3,)): a position set-point of 2·a m from the hover point, flown by the
  paper's controller (`ftdo` + mixer through `control_tick`, 500 Hz, true state).

Observation (float64, 12, clipped to `OBS_BOUND`): ξ − ξ_hover, υ, η (φ, θ, ψ), Ω_b. Reward:
−(‖ξ − ξ_hover‖ + 0.1‖υ‖ + 0.1‖Ω_b‖). Terminated when the vehicle is 5 m from the hover point,
below 0.2 m or tilted beyond 1.2 rad; truncated after `max_steps` (default 1 000 = 10 s).
`reset(seed=s)` seeds both the start perturbation and the scenario's random streams.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from autopilot.control import Mixer, control_tick, make_controller
from autopilot.control.types import Reference
from vehicle_sim.simulator import Simulator

from .flight import DISTURBED, airframe_of

HOVER = (0.0, 0.0, 5.0)
PHYSICS_PER_STEP = 10  # 10 ms per env step at 1 kHz
CONTROL_EVERY = 2  # the controller at 500 Hz in the position mode
POS_SCALE = 2.0  # m of set-point offset per unit of the position action
#: the observation's bounds (values clipped to them): 10 m, 50 m/s, π rad, 50 rad/s
OBS_BOUND = np.array([10.0] * 3 + [50.0] * 3 + [math.pi] * 3 + [50.0] * 3)


class HoverEnv(gym.Env[np.ndarray, np.ndarray]):
    """See the module docstring."""

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, action_mode: str = "rotor", scenario: dict[str, Any] | None = None,
                 max_steps: int = 1000) -> None:
        if action_mode not in ("rotor", "position"):
            raise ValueError(f"action_mode must be 'rotor' or 'position', got {action_mode!r}")
        self.action_mode = action_mode
        base: dict[str, Any] = {"disturbances": copy.deepcopy(DISTURBED)} if scenario is None else copy.deepcopy(scenario)
        base["ground"] = False
        self._base = base
        self.max_steps = max_steps
        if action_mode == "rotor":
            self.action_space = spaces.Box(-1.0, 1.0, (4,), dtype=np.float64)
        else:
            self.action_space = spaces.Box(-1.0, 1.0, (3,), dtype=np.float64)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, dtype=np.float64)
        self.sim: Simulator | None = None
        self._steps = 0

    def _obs(self) -> np.ndarray:
        assert self.sim is not None
        s = self.sim.s
        e = self.sim.euler
        o = np.array([s[0] - HOVER[0], s[1] - HOVER[1], s[2] - HOVER[2], s[3], s[4], s[5],
                      e[0], e[1], e[2], s[10], s[11], s[12]], dtype=np.float64)
        return np.clip(o, -OBS_BOUND, OBS_BOUND)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        rng = self.np_random
        cfg = copy.deepcopy(self._base)
        cfg["seed"] = int(rng.integers(0, 2**31 - 1))
        d = rng.uniform(-0.5, 0.5, 3)
        cfg["initial"] = {"pos": [HOVER[0] + d[0], HOVER[1] + d[1], HOVER[2] + d[2]],
                          "euler": [float(x) for x in rng.uniform(-0.1, 0.1, 3)]}
        self.sim = Simulator(cfg)
        if self.action_mode == "position":
            self._ctl = make_controller("ftdo", airframe_of(cfg))
            st = self._ctl.mixer_settings
            self._mixer = Mixer(self._ctl.airframe, st.exact, st.combined_tilt)
            a = self.sim.act
            self._cmd = (a.w1, a.w2, a.dx, a.dy)
        self._steps = 0
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        sim = self.sim
        if sim is None:
            raise RuntimeError("call reset() before step()")
        a = np.clip(np.asarray(action, dtype=np.float64), self.action_space.low, self.action_space.high)
        if not np.isfinite(a).all():
            raise ValueError(f"non-finite action {action!r}")
        if self.action_mode == "rotor":
            sim.step_held(0.5 * (a[0] + 1.0), 0.5 * (a[1] + 1.0), float(a[2]), float(a[3]), True, PHYSICS_PER_STEP)
        else:
            ref = Reference((HOVER[0] + POS_SCALE * float(a[0]), HOVER[1] + POS_SCALE * float(a[1]),
                             HOVER[2] + POS_SCALE * float(a[2])))
            for i in range(PHYSICS_PER_STEP):
                if i % CONTROL_EVERY == 0:
                    mix = control_tick(self._ctl, self._mixer, sim.t, sim.measurement, ref)
                    if mix is not None:
                        self._cmd = (mix.omega1, mix.omega2, mix.delta_cx, mix.delta_cy)
                c = self._cmd
                sim.step_physical(c[0], c[1], c[2], c[3], True)
        self._steps += 1
        obs = self._obs()
        dist = math.sqrt(float(obs[0] ** 2 + obs[1] ** 2 + obs[2] ** 2))
        reward = -(dist + 0.1 * float(np.linalg.norm(obs[3:6])) + 0.1 * float(np.linalg.norm(obs[9:12])))
        tilt = max(abs(float(obs[6])), abs(float(obs[7])))
        terminated = bool(dist > 5.0 or sim.s[2] < 0.2 or tilt > 1.2 or not np.isfinite(obs).all())
        truncated = self._steps >= self.max_steps
        return obs, reward, terminated, truncated, {"t": sim.t}


def register() -> None:
    """Register `coaxpilot/Hover-v0` (done on import of `coaxbatch` when gymnasium is there)."""
    if "coaxpilot/Hover-v0" not in gym.registry:
        gym.register(id="coaxpilot/Hover-v0", entry_point="coaxbatch.gym_env:HoverEnv", max_episode_steps=None)
