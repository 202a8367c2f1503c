"""Gymnasium environments of one coaxial vehicle on the scalar core (docs/gym.md).

`coaxpilot/Hover-v0` (reach and hold a random target), `coaxpilot/Waypoints-v0` (a random
sequence of waypoints) and `coaxpilot/Track-v0` (the paper's case-d helix under the paper's
profiles, the FTDO's own tracking error of the same world in `info`). PyFlyt's conventions:
terminated on a crash (any ground contact), on leaving the flight dome or beyond an
unrecoverable tilt; truncated on the time limit. The plant is `vehicle_sim.Simulator` (ground
contact on); the agent acts every `1000 / agent_hz` physics steps (default 100 Hz).

Actions (`action=`), Box(−1, 1):

- ``rotor`` (4): Ω1, Ω2 as (a + 1)/2 of Ω_max, δcx, δcy as a·δ_max — the simulator link's
  normalized command, held for the agent step;
- ``attitude`` (4): thrust T = m g (1 + a0), φd, θd = a·ATT_MAX, ψd = π a3, flown by the
  backstepping inner loop of the FTDO controller (`coaxbatch.backstepping`, eq. (34) replaced by
  the command; both FTDOs, command filter, mixer at 500 Hz);
- ``position`` (3): a set-point offset of POS_SCALE·a m from the task's target or reference,
  flown by the whole FTDO controller (`make_controller("ftdo")` + mixer at 500 Hz): residual
  learning on the paper's controller.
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

from .control import BatchController
from .flight import DISTURBED, airframe_of

PHYSICS_HZ = 1000
CONTROL_EVERY = 2  # the controllers at 500 Hz
POS_SCALE = 2.0  # m of set-point offset per unit of the position action
ATT_MAX = 0.6  # rad of φd, θd per unit of the attitude action
TILT_MAX = 1.2  # rad: beyond it the tilt counts as unrecoverable (terminated)
ACTIONS = ("rotor", "attitude", "position")
#: the base observation's bounds (clipped to them): ξ − target 20 m, υ 50 m/s, η π rad, Ω_b 50 rad/s
BASE_BOUND = [20.0] * 3 + [50.0] * 3 + [math.pi] * 3 + [50.0] * 3
#: the paper's case d (sitl_tools/data/scenarios/paper_d.yaml): the profiles, absolute onsets
PAPER_D: list[dict[str, Any]] = [
    {"type": "paper_force", "reading": "normalized", "onsets": [10.0, 30.0, 40.0],
     "amplitude": [1.0, 1.0, 1.0], "omega": 0.1, "start": "absolute"},
    {"type": "paper_moment", "reading": "normalized", "onsets": [10.0, 10.0, 10.0],
     "amplitude": [0.3, 0.3, 0.5], "omega": 0.1, "start": "absolute"},
]


def norm3(x: Any, y: Any, z: Any) -> Any:
    """√(x² + y² + z²) in this order, for floats or arrays (the vector form's floats are the
    scalar's: numpy's sum and `np.linalg.norm` may order the terms otherwise, an ulp apart)."""
    return np.sqrt(x * x + y * y + z * z) if isinstance(x, np.ndarray) else math.sqrt(x * x + y * y + z * z)


def helix(t: float) -> Reference:
    """Case d's helix (reading #14): ξd = (cos t − 1, sin t, 0.5 + 0.05 t), ψd = 0.3 + 0.5 sin 0.5t."""
    c, s = math.cos(t), math.sin(t)
    return Reference((c - 1.0, s, 0.5 + 0.05 * t), (-s, c, 0.05), (-c, -s, 0.0),
                     0.3 + 0.5 * math.sin(0.5 * t), 0.25 * math.cos(0.5 * t), -0.125 * math.sin(0.5 * t))


class CoaxEnv(gym.Env[np.ndarray, np.ndarray]):
    """One task of the module docstring; subclasses set `task`, the dome and the defaults."""

    metadata: dict[str, Any] = {"render_modes": []}
    task = "hover"
    dome_center = (0.0, 0.0, 5.0)
    dome_radius = 8.0  # m: leaving it terminates
    default_steps = 1000  # 10 s at 100 Hz
    extra_obs = 0

    def __init__(self, action: str = "rotor", scenario: dict[str, Any] | None = None,
                 max_steps: int | None = None, agent_hz: float = 100.0) -> None:
        if action not in ACTIONS:
            raise ValueError(f"action must be one of {ACTIONS}, got {action!r}")
        per = PHYSICS_HZ / agent_hz if agent_hz > 0 else 0.0
        if per < 1.0 or per != int(per):
            raise ValueError(f"agent_hz must divide the {PHYSICS_HZ} Hz physics, got {agent_hz!r}")
        self.action = action
        self.physics_per_step = int(per)
        self.agent_dt = self.physics_per_step / PHYSICS_HZ
        base = copy.deepcopy(scenario) if scenario is not None else {"disturbances": self._disturbances()}
        base["ground"] = True
        self._base = base
        self.max_steps = self.default_steps if max_steps is None else int(max_steps)
        self.action_space = spaces.Box(-1.0, 1.0, (3 if action == "position" else 4,), dtype=np.float64)
        bound = np.array(BASE_BOUND + [20.0] * self.extra_obs)
        self.observation_space = spaces.Box(-bound, bound, dtype=np.float64)
        self._bound = bound
        self.sim: Simulator | None = None
        self._steps = 0

    # the task: subclasses override these
    def _disturbances(self) -> list[dict[str, Any]]:
        return copy.deepcopy(DISTURBED)

    def _start(self, rng: np.random.Generator) -> tuple[list[float], list[float]]:
        c = self.dome_center
        d = rng.uniform(-0.5, 0.5, 3)
        return [c[0] + d[0], c[1] + d[1], c[2] + d[2]], [float(x) for x in rng.uniform(-0.1, 0.1, 3)]

    def _new_task(self, rng: np.random.Generator) -> None:
        c = self.dome_center
        d = rng.uniform(-2.0, 2.0, 3)
        self.target = np.array([c[0] + d[0], c[1] + d[1], c[2] + d[2]])

    def _reference(self, t: float) -> Reference:
        """What the position action offsets and the observation is relative to."""
        p = self.target
        return Reference((float(p[0]), float(p[1]), float(p[2])))

    def _extra(self) -> list[float]:
        return []

    def _reward(self, err: float, obs: np.ndarray) -> float:
        o = [float(v) for v in obs]
        return -(err + 0.1 * norm3(o[3], o[4], o[5]) + 0.1 * norm3(o[9], o[10], o[11]))

    def _after_step(self, info: dict[str, Any]) -> bool:
        """Task bookkeeping after an agent step; True: the task is complete (terminated)."""
        return False

    # Gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        rng = self.np_random
        cfg = copy.deepcopy(self._base)
        cfg["seed"] = int(rng.integers(0, 2**31 - 1))
        pos, euler = self._start(rng)
        cfg["initial"] = {"pos": pos, "euler": euler}
        self._cfg = cfg
        self._new_task(rng)
        self.sim = sim = Simulator(cfg)
        a = sim.act
        self._cmd = (a.w1, a.w2, a.dx, a.dy)
        if self.action == "position":
            self._ctl = make_controller("ftdo", airframe_of(cfg))
            st = self._ctl.mixer_settings
            self._mixer = Mixer(self._ctl.airframe, st.exact, st.combined_tilt)
        elif self.action == "attitude":
            self._bctl = BatchController([make_controller("ftdo", airframe_of(cfg))])
            self._mg = self._bctl.law.m[0] * self._bctl.law.g[0]  # type: ignore[union-attr]
        self._steps = 0
        return self._obs(), {"t": 0.0, "target": self._reference(0.0).pos}

    def _obs(self) -> np.ndarray:
        assert self.sim is not None
        s, e = self.sim.s, self.sim.euler
        r = self._reference(self.sim.t).pos
        o = np.array([s[0] - r[0], s[1] - r[1], s[2] - r[2], s[3], s[4], s[5], e[0], e[1], e[2],
                      s[10], s[11], s[12], *self._extra()], dtype=np.float64)
        return np.clip(np.nan_to_num(o, nan=0.0), -self._bound, self._bound)

    def _fly(self, a: np.ndarray) -> None:
        sim = self.sim
        assert sim is not None
        n = self.physics_per_step
        if self.action == "rotor":
            sim.step_held(0.5 * (a[0] + 1.0), 0.5 * (a[1] + 1.0), float(a[2]), float(a[3]), True, n)
            return
        for _ in range(n):
            if (sim.k % CONTROL_EVERY) == 0:
                t = sim.t
                r = self._reference(t)
                if self.action == "position":
                    p = r.pos
                    ref = Reference((p[0] + POS_SCALE * float(a[0]), p[1] + POS_SCALE * float(a[1]),
                                     p[2] + POS_SCALE * float(a[2])), r.vel, r.acc, r.yaw, r.yaw_rate, r.yaw_acc)
                    mix = control_tick(self._ctl, self._mixer, t, sim.measurement, ref)
                    if mix is not None:
                        self._cmd = (mix.omega1, mix.omega2, mix.delta_cx, mix.delta_cy)
                else:
                    law = self._bctl.law
                    law.attitude = (np.array([self._mg * (1.0 + float(a[0]))]),  # type: ignore[union-attr]
                                    np.array([ATT_MAX * float(a[1])]), np.array([ATT_MAX * float(a[2])]))
                    s = sim.s
                    ref = Reference((s[0], s[1], s[2]), yaw=math.pi * float(a[3]))
                    m = self._bctl.tick_state(t, np.array(s, dtype=np.float64).reshape(13, 1), ref)
                    self._cmd = (float(m.omega1[0]), float(m.omega2[0]), float(m.delta_cx[0]), float(m.delta_cy[0]))
            c = self._cmd
            sim.step_physical(c[0], c[1], c[2], c[3], True)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        sim = self.sim
        if sim is None:
            raise RuntimeError("call reset() before step()")
        raw = np.asarray(action, dtype=np.float64)
        if raw.shape != self.action_space.shape or not np.isfinite(raw).all():
            raise ValueError(f"action must be {self.action_space.shape} finite values, got {action!r}")
        self._fly(np.clip(raw, -1.0, 1.0))
        self._steps += 1
        obs = self._obs()
        s = sim.s
        r = self._reference(sim.t).pos
        err = norm3(s[0] - r[0], s[1] - r[1], s[2] - r[2])
        c = self.dome_center
        out = norm3(s[0] - c[0], s[1] - c[1], s[2] - c[2]) > self.dome_radius
        tilt = math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (s[7] * s[7] + s[8] * s[8]))))
        touched = sim.crash != "" or sim.contact_force != (0.0, 0.0, 0.0)
        info: dict[str, Any] = {"t": sim.t, "target": r, "error": err, "crash": sim.crash,
                                "out_of_dome": out, "tilt": tilt}
        done = self._after_step(info)
        finite = all(math.isfinite(v) for v in s)
        terminated = bool(touched or out or tilt > TILT_MAX or not finite or done)
        truncated = self._steps >= self.max_steps
        reward = self._reward(err, obs) + float(info.get("bonus", 0.0))
        return obs, reward, terminated, truncated, info


class HoverEnv(CoaxEnv):
    """`coaxpilot/Hover-v0`: reach and hold a target within 2 m per axis of (0, 0, 5 m)."""


class WaypointsEnv(CoaxEnv):
    """`coaxpilot/Waypoints-v0`: N_WP random waypoints in turn; within REACH of the current one
    it is reached (+BONUS) and the next becomes the target; all reached: terminated."""

    N_WP = 4
    REACH = 0.3  # m
    BONUS = 10.0
    default_steps = 3000  # 30 s
    extra_obs = 4  # the waypoint after the current one, relative to the vehicle (3); waypoints left (1)

    def _new_task(self, rng: np.random.Generator) -> None:
        c = np.array(self.dome_center)
        self.waypoints = c + rng.uniform(-3.0, 3.0, (self.N_WP, 3)) * np.array([1.0, 1.0, 0.6])
        self.index = 0
        self.target = self.waypoints[0]

    def _extra(self) -> list[float]:
        assert self.sim is not None
        s = self.sim.s
        nxt = self.waypoints[min(self.index + 1, self.N_WP - 1)]
        return [float(nxt[0] - s[0]), float(nxt[1] - s[1]), float(nxt[2] - s[2]), float(self.N_WP - self.index)]

    def _after_step(self, info: dict[str, Any]) -> bool:
        info["waypoint"] = self.index
        if info["error"] > self.REACH:
            return False
        info["bonus"] = self.BONUS
        self.index += 1
        if self.index >= self.N_WP:
            return True
        self.target = self.waypoints[self.index]
        return False


class TrackEnv(CoaxEnv):
    """`coaxpilot/Track-v0`: the paper's case d (helix, profiles with onsets at 10/30/40 s,
    plant inertia 1.5 J, start at (0, 0, 0.5 m), ψ 0.3) for 60 s. `info["ftdo_error"]`: ‖ξ − ξd‖
    of the same world (same seed, start, disturbances) flown by the FTDO controller alone in
    lockstep: the baseline. Observation: ξ − ξd, υ, η, Ω_b, then ξ̇d (3) and ψd (1)."""

    dome_center = (-1.0, 0.0, 2.0)
    dome_radius = 6.0
    default_steps = 6000  # 60 s
    extra_obs = 4

    def __init__(self, action: str = "rotor", scenario: dict[str, Any] | None = None,
                 max_steps: int | None = None, agent_hz: float = 100.0) -> None:
        super().__init__(action, scenario, max_steps, agent_hz)
        self._base.setdefault("inertia_scale", 1.5)

    def _disturbances(self) -> list[dict[str, Any]]:
        return copy.deepcopy(PAPER_D)

    def _start(self, rng: np.random.Generator) -> tuple[list[float], list[float]]:
        return [0.0, 0.0, 0.5], [0.0, 0.0, 0.3]

    def _new_task(self, rng: np.random.Generator) -> None:
        self.target = np.zeros(3)

    def _reference(self, t: float) -> Reference:
        return helix(t)

    def _extra(self) -> list[float]:
        assert self.sim is not None
        r = helix(self.sim.t)
        return [r.vel[0], r.vel[1], r.vel[2], r.yaw]

    def _reward(self, err: float, obs: np.ndarray) -> float:
        return -err

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = super().reset(seed=seed, options=options)
        self._base_sim = Simulator(self._cfg)  # the FTDO's flight of the same world
        self._base_ctl = make_controller("ftdo", airframe_of(self._cfg))
        st = self._base_ctl.mixer_settings
        self._base_mix = Mixer(self._base_ctl.airframe, st.exact, st.combined_tilt)
        a = self._base_sim.act
        self._base_cmd = (a.w1, a.w2, a.dx, a.dy)
        info["ftdo_error"] = 0.0
        return obs, info

    def _after_step(self, info: dict[str, Any]) -> bool:
        sim = self._base_sim
        for _ in range(self.physics_per_step):
            if sim.k % CONTROL_EVERY == 0:
                mix = control_tick(self._base_ctl, self._base_mix, sim.t, sim.measurement, helix(sim.t))
                if mix is not None:
                    self._base_cmd = (mix.omega1, mix.omega2, mix.delta_cx, mix.delta_cy)
            c = self._base_cmd
            sim.step_physical(c[0], c[1], c[2], c[3], True)
        s, r = sim.s, helix(sim.t).pos
        info["ftdo_error"] = norm3(s[0] - r[0], s[1] - r[1], s[2] - r[2])
        info["tracking_error"] = info["error"]
        return False


ENVS = {"coaxpilot/Hover-v0": "HoverEnv", "coaxpilot/Waypoints-v0": "WaypointsEnv", "coaxpilot/Track-v0": "TrackEnv"}


def register() -> None:
    """Register the three environments (done on import of `coaxbatch` when gymnasium is there)."""
    for name, cls in ENVS.items():
        if name not in gym.registry:  # each with its native vector form (coaxbatch.gym_vec)
            vec = f"coaxbatch.gym_vec:{cls[:-3]}VecEnv"
            gym.register(id=name, entry_point=f"coaxbatch.gym_env:{cls}", vector_entry_point=vec)
