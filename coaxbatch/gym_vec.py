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

Every action mode is vectorised: ``attitude`` and ``position`` fly one `BatchController` of
the worlds' FTDO controllers, a replaced world's controller restarted with it
(`coaxbatch.splice.restart`: equal to the scalar env to rounding, ≈ 1e-11 relative, as the
batch's tick dt is computed from the batch clock).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from autopilot.control import make_controller

from .control import BatchController, BatchReference
from .flight import airframe_of, vehicle_dict
from .gym_env import ATT_MAX, CONTROL_EVERY, POS_SCALE, TILT_MAX, HoverEnv
from .plant import BatchPlant
from .splice import restart, splice


class HoverVecEnv(VectorEnv[np.ndarray, np.ndarray, np.ndarray]):
    """N Hover-v0 worlds stepped as one batch (see the module docstring)."""

    metadata: dict[str, Any] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 8, action: str = "rotor", scenario: dict[str, Any] | None = None,
                 max_steps: int | None = None, agent_hz: float = 100.0) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be ≥ 1, got {num_envs!r}")
        self.num_envs = num_envs
        # one scalar env per world for its task: configuration, start, target (no physics)
        self._tasks = [HoverEnv(action, scenario, max_steps, agent_hz) for _ in range(num_envs)]
        vehicle = vehicle_dict()  # the packaged vehicle file parsed once, not at every world's reset
        for task in self._tasks:
            task._base.setdefault("vehicle", vehicle)  # noqa: SLF001 - (read only: the parse copies)
        self.action = action
        self.ctl: BatchController | None = None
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
        cfgs = [self._new_world(k) for k in range(n)]
        self.plant = BatchPlant(cfgs)
        if self.action != "rotor":
            self.ctl = BatchController([make_controller("ftdo", airframe_of(c)) for c in cfgs])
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
        if self.action == "rotor":
            wm, dm = p.wmax, p.dmax
            w1 = np.where(self._ended, p.cw1, 0.5 * (a[0] + 1.0) * wm)  # an ended world: its held command
            w2 = np.where(self._ended, p.cw2, 0.5 * (a[1] + 1.0) * wm)
            p.command(w1, w2, np.where(self._ended, p.cdx, a[2] * dm), np.where(self._ended, p.cdy, a[3] * dm))
            for _ in range(self.physics_per_step):
                p.step()
        else:
            self._fly_controlled(p, a)
        self._steps += 1
        for k in np.flatnonzero(self._ended):  # next-step autoreset: the ended worlds start again, now
            cfg = self._new_world(int(k))
            splice(p, int(k), cfg)
            if self.ctl is not None:
                restart(self.ctl, int(k), make_controller("ftdo", airframe_of(cfg)))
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

    def _fly_controlled(self, p: BatchPlant, a: np.ndarray) -> None:
        """The agent step of the ``position`` / ``attitude`` modes: the FTDO at 500 Hz (each
        world's own step parity is the batch's: worlds start on agent-step boundaries)."""
        ctl = self.ctl
        assert ctl is not None
        zero = np.zeros(p.n)
        if self.action == "position":
            t = self.target
            ref = BatchReference((t[0] + POS_SCALE * a[0], t[1] + POS_SCALE * a[1], t[2] + POS_SCALE * a[2]))
        else:
            law = ctl.law
            law.attitude = (law.m * law.g * (1.0 + a[0]), ATT_MAX * a[1], ATT_MAX * a[2])  # type: ignore[union-attr]
            yaw = np.pi * a[3]
        for _ in range(self.physics_per_step):
            if p.k % CONTROL_EVERY == 0:
                x = p.x
                if self.action == "attitude":
                    ref = BatchReference((x[0].copy(), x[1].copy(), x[2].copy()), yaw=yaw, yaw_rate=zero)
                m = ctl.tick(p.t, x[0:3], x[3:6], p.euler(), x[10:13], ref)
                p.command(m.omega1, m.omega2, m.delta_cx, m.delta_cy)
            p.step()
