"""Flying N worlds in process: the batched loop and, for comparison, the scalar one it replaces.

Both loops are the in-process flight of one controller with an ideal state sensor: physics at
the scenario's rate (1 kHz), the control tick every `every` physics steps (2: 500 Hz) on the true
state, the mixer's command held between ticks. `fly_scalar` uses `Simulator` + `make_controller`
+ `Mixer` + `control_tick` exactly as the autopilot's control stages run them; `fly_batch` the
batched forms. tests/unit/test_batch_equality.py and bench/batch_rtf.py use both.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from importlib import resources
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from autopilot.control import AirframeModel, Mixer, control_tick, make_controller
from autopilot.control.base import Controller
from autopilot.control.types import Reference
from vehicle_sim.simulator import Simulator

from . import fused_kernel
from .control import BatchController, BatchReference
from .disturbances import GUST_BLOCK
from .mixer import BatchMix
from .plant import BatchPlant

F64 = NDArray[np.float64]
RefFn = Callable[[float], Reference]

#: the paper's profiles (onsets early, so a short flight sees them), wind and a Dryden gust
DISTURBED: list[dict[str, Any]] = [
    {"type": "paper_force", "onsets": [1.0, 2.0, 3.0]},
    {"type": "paper_moment", "onsets": [1.5, 1.5, 1.5]},
    {"type": "wind", "velocity": [1.5, -0.5, 0.0]},
    {"type": "gust", "sigma": [1.0, 1.0, 0.4]},
]


def vehicle_dict() -> dict[str, Any]:
    """The packaged vehicle (Table 1) as a dict, to vary per world."""
    text = resources.files("vehicle_sim").joinpath("data/glmav.yaml").read_text(encoding="utf-8")
    data: dict[str, Any] = yaml.safe_load(text)
    return data


def world_configs(n: int, disturbances: bool = True, z0: float = 20.0) -> list[dict[str, Any]]:
    """N airborne scenarios that differ as a sweep's variations do: mass, inertia scale, rotor
    coefficients, disturbance amplitudes and onsets, gust σ, seed (world k has seed k)."""
    base = vehicle_dict()
    out = []
    for k in range(n):
        f = (k % 7) / 7.0  # a spread in [0, 1)
        v = copy.deepcopy(base)
        v["body"]["mass"] = base["body"]["mass"] * (0.9 + 0.2 * f)
        v["rotor"]["kappa_beta"] = base["rotor"]["kappa_beta"] * (0.95 + 0.1 * ((k * 3) % 5) / 5.0)
        v["rotor"]["gamma1"] = base["rotor"]["gamma1"] * (0.97 + 0.06 * f)
        cfg: dict[str, Any] = {
            "vehicle": v, "seed": k, "ground": False,
            "inertia_scale": [1.5 - 0.3 * f, 1.5, 1.2 + 0.4 * f],
            "initial": {"pos": [0.0, 0.0, z0], "euler": [0.0, 0.0, 0.1 * f]},
        }
        if disturbances:
            d = copy.deepcopy(DISTURBED)
            d[0]["amplitude"] = [1.0 - 0.3 * f, 0.8 + 0.2 * f, 0.5]
            d[0]["onsets"] = [1.0 + f, 2.0, 3.0 - f]
            d[1]["amplitude"] = [0.3, 0.3 * (1.0 - f), 0.5]
            d[3]["sigma"] = [1.0 + f, 1.0, 0.4]
            cfg["disturbances"] = d
        out.append(cfg)
    return out


def ground_world(k: int = 0) -> dict[str, Any]:
    """World k of `world_configs` with its ground on, started 0.12 m up sinking at 2 m/s and
    drifting at 1 m/s: it touches down within 0.1 s (feet spring, friction sliding) before its
    controller pulls it up (the equality tests' world that touches the ground)."""
    cfg = world_configs(k + 1)[k]
    cfg["ground"] = True
    cfg["initial"] = {"pos": [0.0, 0.0, 0.12], "vel": [1.0, 0.0, -2.0], "euler": [0.05, 0.0, 0.0]}
    return cfg


def airframe_of(cfg: dict[str, Any]) -> AirframeModel:
    """The controller's nominal model of a world: its vehicle file (nominal inertia: the plant's
    ΔJ is the scenario's `inertia_scale`, which the controller does not know)."""
    return AirframeModel.from_dict(cfg.get("vehicle") or vehicle_dict())


def controllers(name: str, cfgs: list[dict[str, Any]]) -> list[Controller]:
    return [make_controller(name, airframe_of(c)) for c in cfgs]


def circle(z0: float = 20.0, radius: float = 1.0, w: float = 0.5) -> RefFn:
    """A C² reference: a horizontal circle at z0 with a slow yaw swing (ξd, ξ̇d, ξ̈d, ψd, ψ̇d, ψ̈d)."""
    def ref(t: float) -> Reference:
        c, s = math.cos(w * t), math.sin(w * t)
        return Reference((radius * (c - 1.0), radius * s, z0), (-radius * w * s, radius * w * c, 0.0),
                         (-radius * w * w * c, -radius * w * w * s, 0.0),
                         0.2 * math.sin(0.3 * t), 0.06 * math.cos(0.3 * t), -0.018 * math.sin(0.3 * t))
    return ref


def fly_scalar(cfg: Any, ctl: Controller, steps: int, ref: RefFn, every: int = 2) -> F64:
    """(steps, 13) true states of the scalar loop after each physics step."""
    sim = Simulator(cfg)
    st = ctl.mixer_settings
    mixer = Mixer(ctl.airframe, st.exact, st.combined_tilt)
    cmd = (sim.act.w1, sim.act.w2, sim.act.dx, sim.act.dy)
    out = np.empty((steps, 13))
    for i in range(steps):
        if i % every == 0:
            t = sim.t
            mix = control_tick(ctl, mixer, t, sim.measurement, ref(t))
            if mix is not None:
                cmd = (mix.omega1, mix.omega2, mix.delta_cx, mix.delta_cy)
        sim.step_physical(cmd[0], cmd[1], cmd[2], cmd[3], True)
        out[i] = sim.s
    return out


def fly_batch(plant: BatchPlant, ctl: BatchController | None, steps: int, ref: RefFn | None,
              every: int = 2, record: bool = True, fused: bool = True) -> F64 | None:
    """(steps, 13, N) states of the batched loop (or None with `record` off); `ctl` None: the
    plant alone under its held command (the "rotor actions" case)."""
    parts = [] if ctl is None else [(ctl, slice(0, plant.n))]
    return fly_batches(plant, parts, steps, ref, every, record, fused)


def fly_batches(plant: BatchPlant, parts: list[tuple[BatchController, slice]], steps: int,
                ref: RefFn | None, every: int = 2, record: bool = True, fused: bool = True) -> F64 | None:
    """`fly_batch` with several controllers, each flying its slice of the plant's worlds (one
    plant for a comparison of controllers: the physics is stepped once for all). One numba
    `ftdo` controller flying every world of a numba plant takes the fused loop
    (`coaxbatch.fused_kernel`, the same bits) unless `fused` is off (the stepwise loop, timed
    beside it by bench/batch_rtf.py)."""
    out = np.empty((steps, 13, plant.n)) if record else None
    if fused and ref is not None and _fusable(plant, parts):
        fly_fused(plant, parts[0][0], steps, ref, every, out)
        return out
    cmd = [plant.cw1.copy(), plant.cw2.copy(), plant.cdx.copy(), plant.cdy.copy()]
    for i in range(steps):
        if parts and ref is not None and i % every == 0:
            x = plant.x
            t = plant.t
            eta = plant.euler() if any(c.backend != "numba" for c, _ in parts) else x[6:9]  # (unused)
            rs = ref(t)
            r = BatchReference.of(rs)
            for ctl, sl in parts:
                if ctl.backend == "numba":
                    mix = ctl.tick_state(t, x[:, sl], rs)
                else:
                    mix = ctl.tick(t, x[0:3, sl], x[3:6, sl], eta[:, sl], x[10:13, sl], r)
                cmd[0][sl], cmd[1][sl], cmd[2][sl], cmd[3][sl] = (
                    mix.omega1, mix.omega2, mix.delta_cx, mix.delta_cy)
            plant.command(cmd[0], cmd[1], cmd[2], cmd[3])
        plant.step()
        if out is not None:
            out[i] = plant.x
    return out


#: physics steps per fused call at most (a call also ends where the gusts' block of normals does)
FUSED_BLOCK = 512


def _fusable(plant: BatchPlant, parts: list[tuple[BatchController, slice]]) -> bool:
    if len(parts) != 1 or not fused_kernel.AVAILABLE:
        return False
    ctl, sl = parts[0]
    return (ctl.backend == "numba" and plant.backend == "numba" and plant.k0 is None
            and ctl.restarted is None and range(plant.n)[sl] == range(plant.n))


def fly_fused(plant: BatchPlant, ctl: BatchController, steps: int, ref: RefFn, every: int,
              out: F64 | None) -> None:
    """`fly_batches`' loop for one numba ftdo controller on every world: blocks of FUSED_BLOCK
    steps, each one `fused_kernel.fly` call (the plant's and controller's arrays packed before,
    unpacked after, as `BatchPlant._step_compiled` and `BatchController.tick_state` do)."""
    h, n = plant.h, plant.n
    dist = plant.dist
    kind, off, cont, dp = dist.packed()
    lim = np.array([plant.wmin, plant.wmax, plant.dmax, np.ones(n)])
    c = plant.gnd.arrays
    acc = np.zeros((12, n))
    gusts = dist.gusts
    done = 0
    while done < steps:
        k = min(FUSED_BLOCK, steps - done)
        g0 = 0
        if gusts:
            if gusts[0]._i >= GUST_BLOCK:  # noqa: SLF001 - the gusts advance together
                for g in gusts:
                    g._refill()  # noqa: SLF001
            g0 = gusts[0]._i  # noqa: SLF001
            assert all(g._i == g0 for g in gusts)  # noqa: SLF001
            k = min(k, GUST_BLOCK - g0)
        k0 = plant.k
        refs = np.array([[*r.pos, *r.vel, *r.acc, r.yaw, r.yaw_rate, r.yaw_acc]
                         for r in (ref((k0 + j) * h) for j in range(k) if (done + j) % every == 0)]).reshape(-1, 12)
        gu = np.array([g.u for g in gusts]).reshape(len(gusts), 3, n)
        act = np.array([plant.aw1, plant.aw2, plant.adx, plant.ady, plant.cw1, plant.cw2, plant.cdx,
                        plant.cdy, plant.hw1, plant.hw2, plant.hdx, plant.hdy, plant.em_h, plant.em_1,
                        plant.es_h, plant.es_1, plant.stau])
        bat = np.array([plant.p_av, plant.r_int, plant.charge, plant.consumed_mah, plant.consumed_wh,
                        plant.power, plant.voltage, plant.current])
        wr = np.array(plant.wr_end)
        x = plant.x.copy()
        rec = out[done:done + k] if out is not None else np.empty((0, 13, n))
        t_last, j_bad, w_bad = fused_kernel.fly(
            k, k0, done, every, 3 * g0, h, refs, x, act, plant._par, bat, wr, plant.terminated, dist.has_air,  # noqa: SLF001
            dist.has_norm_torque, c.pb, c.npt, c.gp, c.pa, c.pf, c.cf, c.ci, kind, off, cont, dp, gu, dist.gbuf,
            acc, ctl._kg, ctl._ks, ctl._ko, ctl.held, ctl.dt_nominal, ctl.dt_max, ctl._t_last,  # noqa: SLF001
            not ctl._ticked, lim, rec, out is not None)  # noqa: SLF001
        ran = k if j_bad < 0 else j_bad
        for g, u in zip(gusts, gu, strict=True):
            g.u[...] = u
            g._i += ran  # noqa: SLF001
        plant.x = x
        plant.aw1, plant.aw2, plant.adx, plant.ady = act[0], act[1], act[2], act[3]
        plant.cw1, plant.cw2, plant.cdx, plant.cdy = act[4], act[5], act[6], act[7]
        plant.hw1, plant.hw2, plant.hdx, plant.hdy = act[8], act[9], act[10], act[11]
        plant.charge, plant.consumed_mah, plant.consumed_wh = bat[2], bat[3], bat[4]
        plant.power, plant.voltage, plant.current = bat[5], bat[6], bat[7]
        plant.wr_end = (wr[0], wr[1], wr[2], wr[3], wr[4], wr[5])
        plant.k += ran
        plant.t = plant.k * h
        ctl._t_last, ctl._ticked = t_last, True  # noqa: SLF001
        o = ctl._ko  # noqa: SLF001
        ctl.last = BatchMix(o[0].copy(), o[1].copy(), o[2].copy(), o[3].copy(), o[4].copy(), o[5].copy(),
                            o[6].copy(), o[7].copy(), o[14].astype(np.int64))
        ctl.theta1, ctl.theta2 = o[8:11].copy(), o[11:14].copy()
        if j_bad >= 0:
            bad = np.flatnonzero(~np.isfinite(o[0] + o[1] + o[2] + o[3]))
            raise ValueError(f"non-finite actuator command in worlds {bad.tolist()[:10]}")
        done += k
    if plant.k > 0 and dist.elements:  # the schedule's arrays as the stepwise loop leaves them
        plant._eval_disturbance((plant.k - 1) * h + 0.5 * h)  # noqa: SLF001
