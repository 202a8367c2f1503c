"""The native vector form of `coaxpilot/Hover-v0`: N worlds on one `BatchPlant` (docs/gym.md#vector).

`gymnasium.make_vec("coaxpilot/Hover-v0", num_envs=N, vectorization_mode="vector_entry_point")`
builds `HoverVecEnv`: the physics of the N worlds is one batched step, not N copies of the
scalar environment. Next-step autoreset (Gymnasium's ``AutoresetMode.NEXT_STEP``, PyFlyt's and
Gymnasium's default): the step after world k ended returns its new episode's first observation
with reward 0, the world replaced in the running batch by `coaxbatch.splice`.

World k with seed s is the scalar `HoverEnv` reset with seed s: the same scenario, start,
target and random streams from the same generator, and under the same actions the same
observations (tests/unit/test_gym_vec.py), except at the end: the batch has no ground contact,
so a world is terminated when a contact point comes within reach of the ground (where the scalar
env's contact would start, a few steps before the touch that ends the scalar episode).

Only ``action="rotor"`` is vectorised: the ``attitude`` and ``position`` modes need a batched
controller spliced per world (not done: refused with the reason).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .gym_env import TILT_MAX, HoverEnv
from .plant import BatchPlant
from .splice import splice


class HoverVecEnv(VectorEnv[np.ndarray, np.ndarray, np.ndarray]):
    """N Hover-v0 worlds stepped as one batch (see the module docstring)."""

    metadata: dict[str, Any] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 8, action: str = "rotor", scenario: dict[str, Any] | None = None,
                 max_steps: int | None = None, agent_hz: float = 100.0) -> None:
        if action != "rotor":
            raise ValueError(f"the vector form flies action='rotor' only (a batched controller per "
                             f"world is not spliced yet), got {action!r}")
        if num_envs < 1:
            raise ValueError(f"num_envs must be ≥ 1, got {num_envs!r}")
        self.num_envs = num_envs
        # one scalar env per world for its task: configuration, start, target (no physics)
        self._tasks = [HoverEnv(action, scenario, max_steps, agent_hz) for _ in range(num_envs)]
        t0 = self._tasks[0]
        self.single_action_space = t0.action_space
        self.single_observation_space = t0.observation_space
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.max_steps = t0.max_steps
        self.physics_per_step = t0.physics_per_step
        self._bound = t0._bound  # noqa: SLF001
        self.dome_center = np.array(t0.dome_center).reshape(3, 1)
        self.dome_radius = t0.dome_radius
        self.plant: BatchPlant | None = None
        self._ended = np.zeros(num_envs, dtype=bool)
        self._steps = np.zeros(num_envs, dtype=np.int64)
        self.target = np.zeros((3, num_envs))

    def _new_world(self, k: int) -> dict[str, Any]:
        """World k's next episode as the scalar env's reset draws it (its own generator)."""
        task = self._tasks[k]
        rng = task.np_random
        cfg: dict[str, Any] = {**task._base}  # noqa: SLF001 - read only; copied by the plant's parse
        cfg["seed"] = int(rng.integers(0, 2**31 - 1))
        pos, euler = task._start(rng)  # noqa: SLF001
        cfg["initial"] = {"pos": pos, "euler": euler}
        task._new_task(rng)  # noqa: SLF001
        self.target[:, k] = task.target
        self._steps[k] = 0
        return cfg

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        n = self.num_envs
        seeds = seed if isinstance(seed, list) else [None if seed is None else seed + k for k in range(n)]
        if len(seeds) != n:
            raise ValueError(f"reset: {len(seeds)} seeds for {n} worlds")
        for task, s in zip(self._tasks, seeds, strict=True):
            if s is not None or task._np_random is None:  # noqa: SLF001
                task._np_random, _ = seeding.np_random(s)  # noqa: SLF001 - as gym.Env.reset seeds it
        self.plant = BatchPlant([self._new_world(k) for k in range(n)])
        self._ended[:] = False
        return self._obs(), {}

    def _obs(self) -> np.ndarray:
        p = self.plant
        assert p is not None
        x, e = p.x, p.euler()
        o = np.concatenate([x[0:3] - self.target, x[3:6], e, x[10:13]]).T
        return np.clip(np.nan_to_num(o, nan=0.0), -self._bound, self._bound)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        p = self.plant
        if p is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != self.action_space.shape or not np.isfinite(a).all():
            raise ValueError(f"actions must be {self.action_space.shape} finite values, got shape {a.shape}")
        a = np.clip(a, -1.0, 1.0).T
        wm, dm = p.wmax, p.dmax
        w1 = np.where(self._ended, p.cw1, 0.5 * (a[0] + 1.0) * wm)  # an ended world: its held command
        w2 = np.where(self._ended, p.cw2, 0.5 * (a[1] + 1.0) * wm)
        p.command(w1, w2, np.where(self._ended, p.cdx, a[2] * dm), np.where(self._ended, p.cdy, a[3] * dm))
        for _ in range(self.physics_per_step):
            p.step()
        self._steps += 1
        for k in np.flatnonzero(self._ended):  # next-step autoreset: the ended worlds start again, now
            splice(p, int(k), self._new_world(int(k)))
        x = p.x
        obs = self._obs()
        err = np.sqrt(((x[0:3] - self.target) ** 2).sum(axis=0))
        out = np.sqrt(((x[0:3] - self.dome_center) ** 2).sum(axis=0)) > self.dome_radius
        tilt = np.arccos(np.clip(1.0 - 2.0 * (x[7] * x[7] + x[8] * x[8]), -1.0, 1.0))
        reward = -(err + 0.1 * np.sqrt((obs[:, 3:6] ** 2).sum(axis=1)) + 0.1 * np.sqrt((obs[:, 9:12] ** 2).sum(axis=1)))
        term = p.terminated | out | (tilt > TILT_MAX) | ~np.isfinite(x).all(axis=0)
        trunc = self._steps >= self.max_steps
        was = self._ended
        reward = np.where(was, 0.0, reward)
        term = np.where(was, False, term)
        trunc = np.where(was, False, trunc) & ~term
        self._ended = term | trunc
        info = {"error": err, "t": (p.k - (p.k0 if p.k0 is not None else 0)) * p.h}
        return obs, reward, term, trunc, info
