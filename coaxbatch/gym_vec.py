"""The native vector form of `coaxpilot/Hover-v0`: N worlds on one `BatchPlant` (docs/gym.md#vector).

`gymnasium.make_vec("coaxpilot/Hover-v0", num_envs=N, vectorization_mode="vector_entry_point")`
builds `HoverVecEnv`: the physics of the N worlds is one batched step, not N copies of the
scalar environment. Next-step autoreset (Gymnasium's ``AutoresetMode.NEXT_STEP``, PyFlyt's and
Gymnasium's default): the step after world k ended returns its new episode's first observation
with reward 0, the world replaced in the running batch by `coaxbatch.splice`.

World k with seed s is the scalar `HoverEnv` reset with seed s: the same scenario, start,
target and random streams from the same generator, and under the same actions the same
observations and terminations (tests/unit/test_gym_vec.py): the batch has the scalar's ground
contact (`coaxbatch.ground`), so a world ends on the same touch of the ground as the scalar env.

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
from .gym_env import (
    ATT_MAX,
    CONTROL_EVERY,
    POS_SCALE,
    TILT_MAX,
    CoaxEnv,
    HoverEnv,
    TrackEnv,
    WaypointsEnv,
    norm3,
)
from .plant import BatchPlant
from .splice import restart, splice

F64 = np.ndarray


def _rows(ref: BatchReference, n: int) -> F64:
    """(3, n) of ξd."""
    return np.array([np.broadcast_to(np.asarray(v, dtype=np.float64), (n,)) for v in ref.pos])


class HoverVecEnv(VectorEnv[np.ndarray, np.ndarray, np.ndarray]):
    """N Hover-v0 worlds stepped as one batch (see the module docstring). Subclasses change the
    task by `task_cls`, `_reference`, `_extra`, `_reward`, and `baseline` (N more worlds flown
    by the FTDO alone on the task's reference: Track-v0's `info["ftdo_error"]`)."""

    metadata: dict[str, Any] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}
    task_cls: type[CoaxEnv] = HoverEnv
    baseline = False

    def __init__(self, num_envs: int = 8, action: str = "rotor", scenario: dict[str, Any] | None = None,
                 max_steps: int | None = None, agent_hz: float = 100.0) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be ≥ 1, got {num_envs!r}")
        self.num_envs = num_envs
        # one scalar env per world for its task: configuration, start, target (no physics)
        self._tasks = [self.task_cls(action, scenario, max_steps, agent_hz) for _ in range(num_envs)]
        vehicle = vehicle_dict()  # the packaged vehicle file parsed once, not at every world's reset
        for task in self._tasks:
            task._base.setdefault("vehicle", vehicle)  # noqa: SLF001 - (read only: the parse copies)
        self.action = action
        self.ctl: BatchController | None = None
        self.base_ctl: BatchController | None = None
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

    # the task (Hover-v0): a fixed target per episode
    def _reference(self, tw: F64) -> BatchReference:
        """ξd, ξ̇d, ξ̈d, ψd… of the N agent worlds at their own times tw."""
        t = self.target
        return BatchReference((t[0], t[1], t[2]))

    def _extra(self, tw: F64) -> list[F64]:
        return []

    def _reward(self, err: F64, obs: F64) -> F64:
        return -(err + 0.1 * norm3(obs[:, 3], obs[:, 4], obs[:, 5]) + 0.1 * norm3(obs[:, 9], obs[:, 10], obs[:, 11]))

    def _after_step(self, err: F64, live: F64, info: dict[str, Any]) -> tuple[F64, F64]:
        """Task bookkeeping of the worlds `live` (not just reset): (bonus, task complete)."""
        return np.zeros(self.num_envs), np.zeros(self.num_envs, dtype=bool)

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

    def _times(self) -> F64:
        """Each world's own time (k − k0)·h, agent worlds then baseline worlds."""
        p = self.plant
        assert p is not None
        k = np.full(p.n, p.k) if p.k0 is None else p.k - p.k0
        return k * p.h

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
        self.plant = BatchPlant(cfgs + cfgs if self.baseline else cfgs)
        if self.action != "rotor":
            self.ctl = BatchController([make_controller("ftdo", airframe_of(c)) for c in cfgs])
        if self.baseline:
            self.base_ctl = BatchController([make_controller("ftdo", airframe_of(c)) for c in cfgs])
        self._ended[:] = False
        info: dict[str, Any] = {"ftdo_error": np.zeros(n)} if self.baseline else {}
        return self._obs(), info

    def _obs(self) -> np.ndarray:
        p = self.plant
        assert p is not None
        n = self.num_envs
        tw = self._times()[:n]
        x, e = p.x[:, :n], p.euler()[:, :n]
        o = np.concatenate([x[0:3] - _rows(self._reference(tw), n), x[3:6], e, x[10:13], *self._extra(tw)]).T
        return np.clip(np.nan_to_num(o, nan=0.0), -self._bound, self._bound)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        p = self.plant
        if p is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != self.action_space.shape or not np.isfinite(a).all():
            raise ValueError(f"actions must be {self.action_space.shape} finite values, got shape {a.shape}")
        self._fly(p, np.clip(a, -1.0, 1.0).T)
        self._steps += 1
        n = self.num_envs
        for k in np.flatnonzero(self._ended):  # next-step autoreset: the ended worlds start again, now
            k = int(k)
            cfg = self._new_world(k)
            splice(p, k, cfg)
            if self.ctl is not None:
                restart(self.ctl, k, make_controller("ftdo", airframe_of(cfg)))
            if self.base_ctl is not None:
                splice(p, n + k, cfg)
                restart(self.base_ctl, k, make_controller("ftdo", airframe_of(cfg)))
        tw = self._times()
        x = p.x[:, :n]
        obs = self._obs()
        d = x[0:3] - _rows(self._reference(tw[:n]), n)
        err = norm3(d[0], d[1], d[2])
        c = x[0:3] - self.dome_center
        out = norm3(c[0], c[1], c[2]) > self.dome_radius
        tilt = np.arccos(np.clip(1.0 - 2.0 * (x[7] * x[7] + x[8] * x[8]), -1.0, 1.0))
        # as the scalar env: a crash or any ground contact ends the episode
        term = p.terminated[:n] | p.touched()[:n] | out | (tilt > TILT_MAX) | ~np.isfinite(x).all(axis=0)
        trunc = self._steps >= self.max_steps
        was = self._ended
        info: dict[str, Any] = {"error": err, "t": tw[:n]}
        bonus, done = self._after_step(err, ~was, info)
        reward = np.where(was, 0.0, self._reward(err, obs) + bonus)
        term = np.where(was, False, term | done)
        trunc = np.where(was, False, trunc) & ~term
        self._ended = term | trunc
        if self.baseline:
            xb = p.x[0:3, n:]
            info["tracking_error"] = err
            db = xb - _rows(self._reference(tw[n:]), n)
            info["ftdo_error"] = norm3(db[0], db[1], db[2])
        return obs, reward, term, trunc, info

    def _fly(self, p: BatchPlant, a: np.ndarray) -> None:
        """One agent step: the physics steps, the FTDO ticks at 500 Hz where a controller flies
        (each world's own step parity is the batch's: worlds start on agent-step boundaries)."""
        n = self.num_envs
        ended = self._ended
        cmd = [p.cw1.copy(), p.cw2.copy(), p.cdx.copy(), p.cdy.copy()]
        if self.action == "rotor":  # an ended world keeps its held command
            wm, dm = p.wmax[:n], p.dmax[:n]
            for i, v in enumerate((0.5 * (a[0] + 1.0) * wm, 0.5 * (a[1] + 1.0) * wm, a[2] * dm, a[3] * dm)):
                cmd[i][:n] = np.where(ended, cmd[i][:n], v)
            p.command(*cmd)
        elif self.action == "attitude":
            law = self.ctl.law  # type: ignore[union-attr]
            law.attitude = (law.m * law.g * (1.0 + a[0]), ATT_MAX * a[1], ATT_MAX * a[2])  # type: ignore[union-attr]
        ticks = self.ctl is not None or self.base_ctl is not None
        for _ in range(self.physics_per_step):
            if ticks and p.k % CONTROL_EVERY == 0:
                x, eta, tw = p.x, p.euler(), self._times()
                if self.ctl is not None:
                    r = self._reference(tw[:n])
                    if self.action == "position":
                        pos = tuple(np.asarray(r.pos[i]) + POS_SCALE * a[i] for i in range(3))
                        ref = BatchReference(pos, r.vel, r.acc, r.yaw, r.yaw_rate, r.yaw_acc)
                    else:
                        ref = BatchReference((x[0, :n].copy(), x[1, :n].copy(), x[2, :n].copy()),
                                             yaw=np.pi * a[3], yaw_rate=np.zeros(n))
                    m = self.ctl.tick(p.t, x[0:3, :n], x[3:6, :n], eta[:, :n], x[10:13, :n], ref)
                    for i, v in enumerate((m.omega1, m.omega2, m.delta_cx, m.delta_cy)):
                        cmd[i][:n] = v
                if self.base_ctl is not None:
                    m = self.base_ctl.tick(p.t, x[0:3, n:], x[3:6, n:], eta[:, n:], x[10:13, n:],
                                           self._reference(tw[n:]))
                    for i, v in enumerate((m.omega1, m.omega2, m.delta_cx, m.delta_cy)):
                        cmd[i][n:] = v
                p.command(*cmd)
            p.step()


def helix_rows(t: F64) -> BatchReference:
    """`gym_env.helix` at N times (the same expressions on arrays)."""
    c, s = np.cos(t), np.sin(t)
    z = np.zeros_like(t)
    return BatchReference((c - 1.0, s, 0.5 + 0.05 * t), (-s, c, z + 0.05), (-c, -s, z),
                          0.3 + 0.5 * np.sin(0.5 * t), 0.25 * np.cos(0.5 * t), -0.125 * np.sin(0.5 * t))


class TrackVecEnv(HoverVecEnv):
    """N Track-v0 worlds and their N FTDO baselines in one batch of 2N (`info["ftdo_error"]`,
    `info["tracking_error"]`: arrays of N)."""

    task_cls = TrackEnv
    baseline = True

    def _reference(self, tw: F64) -> BatchReference:
        return helix_rows(tw)

    def _extra(self, tw: F64) -> list[F64]:
        r = helix_rows(tw)
        return [np.array([r.vel[0], r.vel[1], r.vel[2], r.yaw])]

    def _reward(self, err: F64, obs: F64) -> F64:
        return -err


class WaypointsVecEnv(HoverVecEnv):
    """N Waypoints-v0 worlds (`info["waypoint"]`, `info["bonus"]`: arrays of N)."""

    task_cls = WaypointsEnv

    def __init__(self, num_envs: int = 8, action: str = "rotor", scenario: dict[str, Any] | None = None,
                 max_steps: int | None = None, agent_hz: float = 100.0) -> None:
        super().__init__(num_envs, action, scenario, max_steps, agent_hz)
        self.n_wp = WaypointsEnv.N_WP
        self.waypoints = np.zeros((num_envs, self.n_wp, 3))
        self.index = np.zeros(num_envs, dtype=np.int64)

    def _new_world(self, k: int) -> dict[str, Any]:
        cfg = super()._new_world(k)
        task = self._tasks[k]
        assert isinstance(task, WaypointsEnv)
        self.waypoints[k] = task.waypoints
        self.index[k] = 0
        return cfg

    def _extra(self, tw: F64) -> list[F64]:
        p = self.plant
        assert p is not None
        n = self.num_envs
        nxt = self.waypoints[np.arange(n), np.minimum(self.index + 1, self.n_wp - 1)].T
        return [nxt - p.x[0:3, :n], (self.n_wp - self.index)[None, :].astype(np.float64)]

    def _after_step(self, err: F64, live: F64, info: dict[str, Any]) -> tuple[F64, F64]:
        info["waypoint"] = self.index.copy()
        hit = live & (err <= WaypointsEnv.REACH)
        self.index = np.where(hit, self.index + 1, self.index)
        done = self.index >= self.n_wp
        nxt = self.waypoints[np.arange(self.num_envs), np.minimum(self.index, self.n_wp - 1)].T
        self.target = np.where(hit & ~done, nxt, self.target)
        bonus = np.where(hit, WaypointsEnv.BONUS, 0.0)
        info["bonus"] = bonus
        return bonus, done
