"""The disturbance schedule of N worlds as arrays: the same elements as `vehicle_sim.disturbances`
(paper profiles, steps, ramps, sines, wind, Dryden-form gusts), one array per parameter.

Why built from the scalar parse: each world's schedule is parsed and validated by
`parse_disturbances` (one reading of the YAML keys), then the worlds' elements are stacked
position by position. Every world must have the same list of element types (the values differ:
onsets, amplitudes, σ, seeds); a schedule that differs in structure is an error naming the world.

Each element adds into the (12, N) accumulator with the scalar's operation, `acc + x` where the
element is active and `acc` unchanged where not, so world k's floats are the scalar's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from vehicle_sim.disturbances import Disturbances, Gust, PaperProfile, Window
from vehicle_sim.rng import seed_for
from vehicle_sim.schema import Node

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

#: gust normals drawn per world at a time (3 per step): 3·GUST_BLOCK floats per world
GUST_BLOCK = 1024


def _col(vals: Sequence[float]) -> F64:
    return np.array(vals, dtype=np.float64)


def _vec(vals: Sequence[tuple[float, float, float]]) -> F64:
    """(3, N) from N 3-tuples."""
    return np.array(vals, dtype=np.float64).T.copy()


class BatchPaper:
    """d_i(t) = k a_i sin(ω t_arg)·H(t − t_i) per world (`PaperProfile`)."""

    def __init__(self, els: list[PaperProfile]) -> None:
        e0 = els[0]
        if any(e.offset != e0.offset or e.continuous != e0.continuous for e in els):
            raise ValueError("paper profile: every world needs the same reading and start")
        self.offset = e0.offset
        self.continuous = e0.continuous
        self.scale = _col([e.scale for e in els])
        self.onsets = _vec([e.onsets for e in els])
        self.amp = _vec([e.amplitude for e in els])
        self.omega = _col([e.omega for e in els])
        self.first = float(self.onsets.min())

    def add(self, t: float | F64, acc: F64) -> None:
        if np.all(t < self.first):  # before every onset of every world: nothing (and no sin)
            return
        o, w, k = self.offset, self.omega, self.scale
        sn = None if self.continuous else np.sin(w * t)
        for i in range(3):
            ti = self.onsets[i]
            s = np.sin(w * (t - ti)) if sn is None else sn
            acc[o + i] = np.where(t >= ti, acc[o + i] + (k * self.amp[i] * s), acc[o + i])


class BatchWindow:
    """A vector signal active on [t_start, t_end) per world: step, ramp or sine (`Window`)."""

    def __init__(self, els: list[Window]) -> None:
        e0 = els[0]
        if any(e.offset != e0.offset or e.shape != e0.shape for e in els):
            raise ValueError("window element: every world needs the same type")
        self.offset = e0.offset
        self.shape = e0.shape
        self.value = _vec([e.value for e in els])
        self.bias = _vec([e.bias for e in els])
        self.t0 = _col([e.t_start for e in els])
        self.t1 = _col([e.t_end for e in els])
        self.dur = _col([e.duration for e in els])
        self._dur_safe = np.where(self.dur > 0.0, self.dur, 1.0)
        self.freq = _col([e.freq_hz for e in els])
        self.phase = _col([e.phase for e in els])

    def add(self, t: float | F64, acc: F64) -> None:
        on = (t >= self.t0) & (t < self.t1)
        o, v = self.offset, self.value
        if self.shape == "step":
            terms = [v[0], v[1], v[2]]
        elif self.shape == "ramp":
            f = np.where(self.dur <= 0.0, 1.0, np.minimum(1.0, (t - self.t0) / self._dur_safe))
            terms = [f * v[0], f * v[1], f * v[2]]
        else:
            s = np.sin(2.0 * math.pi * self.freq * (t - self.t0) + self.phase)
            b = self.bias
            terms = [b[0] + v[0] * s, b[1] + v[1] * s, b[2] + v[2] * s]
        for i in range(3):
            acc[o + i] = np.where(on, acc[o + i] + terms[i], acc[o + i])


class BatchGust:
    """First-order Gauss–Markov air velocity per axis and world (`Gust`), u ← a u + σ b n.

    World k draws from the same PCG64 stream as the scalar gust of its seed: the generator is
    seeded by `seed_for(seed, stream name)`; the first three normals started the scalar `u` (taken
    from the parsed element), the rest come GUST_BLOCK steps at a time (numpy's standard normals
    are the same sequence whatever the block size).
    """

    def __init__(self, els: list[Gust], seeds: list[int], names: list[str]) -> None:
        self.sigma = _vec([e.sigma for e in els])
        self.a = _col([e.a for e in els])
        self.b = _col([e.b for e in els])
        self.u = _vec([(e.u[0], e.u[1], e.u[2]) for e in els])
        self.t0 = _col([e.t_start for e in els])
        self.t1 = _col([e.t_end for e in els])
        self._gens = [np.random.Generator(np.random.PCG64(seed_for(s, n))) for s, n in zip(seeds, names, strict=True)]
        for g in self._gens:
            g.standard_normal(3)  # the three the scalar element's initial u used
        #: (N, 3·B): world k's next B steps of normals in row k, step j's axis ax at 3j + ax (the
        #: order its stream draws them: no reordering copy); `BatchDisturbances` makes it a view
        #: of its (G, N, 3·B) array, which the fused loop reads in place
        self._buf: F64 = np.empty((len(els), 3 * GUST_BLOCK))
        self._i = GUST_BLOCK  # the next step's index in the block (empty: the first advance refills)

    def _refill(self) -> None:
        for g, row in zip(self._gens, self._buf, strict=True):
            g.standard_normal(out=row)
        self._i = 0

    def advance(self) -> None:
        if self._i >= GUST_BLOCK:
            self._refill()
        c = 3 * self._i
        self._i += 1
        a, b, u, s, n = self.a, self.b, self.u, self.sigma, self._buf
        for ax in range(3):
            u[ax] = a * u[ax] + s[ax] * b * n[:, c + ax]

    def add(self, t: float | F64, acc: F64) -> None:
        on = (self.t0 <= t) & (t < self.t1)
        for ax in range(3):
            acc[9 + ax] = np.where(on, acc[9 + ax] + self.u[ax], acc[9 + ax])


BatchElement = BatchPaper | BatchWindow | BatchGust

#: the element kinds of `BatchDisturbances.packed` (coaxbatch/fused_kernel.py)
PAPER, STEP, RAMP, SINE, GUST = range(5)
NP_ROWS = 12


def _stream_name(node: Node, index: int) -> str:
    """The gust's stream name as `parse_element` reads it (default ``disturbances[i]``)."""
    raw = node.get_list("disturbances")[index]
    name = raw.get("stream") if isinstance(raw, Mapping) else None
    return str(name) if name is not None else f"disturbances[{index}]"


class BatchDisturbances:
    """The stacked schedules; `evaluate(t)` returns the (12, N) accumulator (layout of the scalar)."""

    def __init__(self, scheds: list[Disturbances], nodes: list[Node], seeds: list[int]) -> None:
        n_el = len(scheds[0].elements)
        for k, d in enumerate(scheds):
            kinds = [type(e).__name__ for e in d.elements]
            if kinds != [type(e).__name__ for e in scheds[0].elements]:
                raise ValueError(f"world {k}: disturbance schedule {kinds} differs in structure from world 0's")
        self.n = len(scheds)
        self.elements: list[BatchElement] = []
        self.gusts: list[BatchGust] = []
        for i in range(n_el):
            col = [d.elements[i] for d in scheds]
            e0 = col[0]
            if isinstance(e0, PaperProfile):
                self.elements.append(BatchPaper([e for e in col if isinstance(e, PaperProfile)]))
            elif isinstance(e0, Window):
                self.elements.append(BatchWindow([e for e in col if isinstance(e, Window)]))
            elif isinstance(e0, Gust):
                g = BatchGust([e for e in col if isinstance(e, Gust)], seeds, [_stream_name(nd, i) for nd in nodes])
                self.elements.append(g)
                self.gusts.append(g)
            else:
                raise ValueError(f"disturbance element {type(e0).__name__} is not batched")
        #: the gusts' blocks of normals, one array (`BatchGust._buf` a view of row e)
        self.gbuf: F64 = np.empty((len(self.gusts), self.n, 3 * GUST_BLOCK))
        for e, g in enumerate(self.gusts):
            self.gbuf[e] = g._buf  # noqa: SLF001 - (unfilled: nothing drawn yet)
            g._buf = self.gbuf[e]  # noqa: SLF001
        self.has_air = scheds[0].has_air
        self.has_norm_torque = scheds[0].has_norm_torque
        self.acc: F64 = np.zeros((12, self.n))
        self._packed: tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], F64] | None = None

    def packed(self) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], F64]:
        """(kind, offset, continuous, params (E, NP_ROWS, N)) of the elements, the layout
        `fused_kernel` reads (its docstring; made once)."""
        if self._packed is None:
            self._packed = _pack(self)
        return self._packed

    def advance(self) -> None:
        for g in self.gusts:
            g.advance()

    def evaluate(self, t: float | F64) -> F64:
        """At time t: one float for every world, or an array of N (each world's own time)."""
        acc = self.acc = np.zeros((12, self.n))
        for e in self.elements:
            e.add(t, acc)
        return acc


def _pack(d: BatchDisturbances) -> tuple[I64, I64, I64, F64]:
    """`BatchDisturbances.packed`."""
    ne, n = len(d.elements), d.n
    kind, off, cont = np.zeros(ne, np.int64), np.zeros(ne, np.int64), np.zeros(ne, np.int64)
    par = np.zeros((ne, NP_ROWS, n))
    for e, el in enumerate(d.elements):
        p = par[e]
        if isinstance(el, BatchPaper):
            kind[e], off[e], cont[e] = PAPER, el.offset, int(el.continuous)
            p[0], p[1:4], p[4:7], p[7] = el.scale, el.onsets, el.amp, el.omega
        elif isinstance(el, BatchWindow):
            kind[e], off[e] = {"step": STEP, "ramp": RAMP, "sine": SINE}[el.shape], el.offset
            p[0:3], p[3:6], p[6], p[7], p[8], p[9] = el.value, el.bias, el.t0, el.t1, el.dur, el._dur_safe
            p[10], p[11] = el.freq, el.phase
        else:
            kind[e], off[e] = GUST, 9
            p[0:3], p[3], p[4], p[5], p[6] = el.sigma, el.a, el.b, el.t0, el.t1
    return kind, off, cont, par
