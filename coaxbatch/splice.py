"""One world of a running batch replaced by a fresh one: the vector environments' autoreset.

The batch steps its worlds in lockstep, so a world cannot restart its clock; instead the new
world's episode starts at the batch's current step (`BatchPlant.k0`) and its disturbance
schedule is evaluated in its own time ((k − k0)·h + h/2, the same floats as the scalar's k·h +
h/2). Its parameters, actuator, battery and disturbance states are those of
`BatchPlant([cfg])` (the scalar `Simulator`'s reading of cfg), copied into column k; its gust
streams continue from the new world's own generators, the normals already drawn for the other
worlds left in place. So world k flies from then on as `Simulator(cfg)` alone would
(tests/unit/test_gym_vec.py).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from autopilot.control.base import Controller

from .backstepping import BatchBackstepping
from .control import BatchController
from .disturbances import BatchGust, BatchPaper
from .plant import BatchPlant

#: never copied by column: the gust's block of normals (N, 3·B), replaced below
_SKIP = frozenset({"k0", "_buf"})


def _copy_columns(dst: Any, src: Any, k: int, n: int) -> None:
    """Every per-world array of dst (last axis N) gets src's column 0 at column k."""
    for name, v in vars(dst).items():
        if name in _SKIP or not isinstance(v, np.ndarray) or v.ndim == 0 or v.shape[-1] != n:
            continue
        w = getattr(src, name, None)
        if isinstance(w, np.ndarray):  # (state src has not made yet, e.g. before its first tick: skipped)
            v[..., k] = w[..., 0]


def splice(plant: BatchPlant, k: int, cfg: Any) -> None:
    """World k of `plant` becomes a new world of configuration cfg, starting now."""
    if plant.backend != "numpy":
        raise ValueError("splice: the numpy form only")
    new = BatchPlant([cfg])
    n = plant.n
    mine, theirs = plant.dist.elements, new.dist.elements
    if [type(e) for e in mine] != [type(e) for e in theirs]:
        raise ValueError("splice: the new world's disturbance schedule differs in structure")
    # arrays replaced by each step (x, commands, actuator outputs): writable copies of their own
    _copy_columns(plant, new, k, n)
    plant.wr_end = tuple(np.where(np.arange(n) == k, b[0], a) for a, b in zip(plant.wr_end, new.wr_end, strict=True))
    plant.gnd.replace(k, new.gnd)  # its scalar GroundContact (zc, the plant's view, copied above)
    plant.seeds[k] = new.seeds[0]
    if plant.k0 is None:
        plant.k0 = np.zeros(n, dtype=np.int64)
    plant.k0[k] = plant.k
    plant.terminated[k] = False
    for a, b in zip(mine, theirs, strict=True):
        if isinstance(a, BatchGust) and isinstance(b, BatchGust):
            a._gens[k] = g = b._gens[0]  # noqa: SLF001 - the streams are the gust's own
            i, blk = a._i, a._buf.shape[1] // 3  # noqa: SLF001
            if i < blk:  # the rest of the current block, from the new world's stream
                a._buf[k, 3 * i:] = g.standard_normal(3 * (blk - i))  # noqa: SLF001
        _copy_columns(a, b, k, n)
        if isinstance(a, BatchPaper):
            a.first = float(a.onsets.min())


def restart(ctl: BatchController, k: int, new: Controller) -> None:
    """World k of a batched controller becomes `new` (a fresh scalar controller of the same
    type: its gains and nominal airframe), and its next tick is its first: the observers reset on
    that tick's state, the command filter started on its raw attitude, dt nominal. The tick's dt
    for the others stays t − t_last of the batch clock, so world k's later dt are the same value
    as the scalar's computed from another pair of times (equal to rounding, not bit for bit)."""
    if ctl.backend != "numpy" or not isinstance(ctl.law, BatchBackstepping):
        raise ValueError("restart: the numpy form of the backstepping controllers only")
    one = BatchController([new])
    if one.name != ctl.name:
        raise ValueError(f"restart: world {k} needs a {ctl.name!r} controller, got {one.name!r}")
    n = ctl.n
    law, src = ctl.law, one.law
    assert isinstance(src, BatchBackstepping)
    for a, b in ((ctl, one), (law, src), (law.obs_t, src.obs_t), (law.obs_r, src.obs_r), (ctl.mixer, one.mixer)):
        _copy_columns(a, b, k, n)
    mask = np.zeros(n, dtype=bool) if ctl.restarted is None else ctl.restarted
    mask[k] = True
    ctl.restarted = mask
