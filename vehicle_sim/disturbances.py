"""Composable external disturbances from a YAML schedule (a list under `disturbances:`).

Every element adds to one accumulator of 12 floats, evaluated once per physics step at the step
midpoint (time-only signals) and held over the step:

    acc[0:3]  F_ext  world force [N]                 (forces; also m·F̄ext of the normalized reading)
    acc[3:6]  Γext   body torque [N·m]               (physical torques)
    acc[6:9]  Γ̄ext  normalized torque [rad/s²]      (paper moment, normalized reading; the plant
                                                      applies Γext = M_true(η) Γ̄ext = J_true Ψ(η) Γ̄ext)
    acc[9:12] w      air velocity, world [m/s]       (wind + gusts → quadratic drag in the plant)

Element types (keys; vectors are world for forces/wind, body for torques):

- ``paper_force``: the paper's F̄ext = [sin(0.1t)]·H(t − t_i) (docs/model.md#disturbances).
  Keys `reading` (``normalized``: F_ext = m F̄ext, F̄ in m/s²; ``physical``: the vector is
  F_ext in N),
  `onsets` [10, 30, 40] s (x, y, z), `amplitude` [1, 1, 1], `omega` 0.1 rad/s, `start`
  (``absolute``: sin(ω t)·H(t − t_i), the literal Sine × Step with jumps at the onsets;
  ``continuous``: sin(ω (t − t_i))·H(t − t_i)).
- ``paper_moment``: Γ̄ext = [0.3, 0.3, 0.5] sin(0.1t)·H(t − 10) with the same keys (``normalized``:
  rad/s² in η-coordinates; ``physical``: N·m in body), onsets default [10, 10, 10].
- ``force_step`` / ``torque_step``: `value` from `t_start` until `t_end` (exclusive; null = never).
- ``force_ramp`` / ``torque_ramp``: 0 at `t_start` rising linearly to `value` over `duration`,
  then held until `t_end`.
- ``force_sine`` / ``torque_sine``: `offset` + `amplitude` sin(2π `freq_hz` (t − t_start) + `phase`).
- ``wind``: constant air `velocity` (world, m/s) from `t_start` to `t_end`.
- ``gust``: seeded turbulence added to the air velocity: per world axis a first-order
  Gauss–Markov process with the Dryden longitudinal spectrum Φ(ω) = σ² (2L/πV)/(1 + (Lω/V)²),
  i.e. time constant L/V, stationary std `sigma`, `length_scale` L [m], `airspeed` V [m/s];
  discretized exactly per physics step, u_{k+1} = a u_k + σ √(1 − a²) n_k, a = e^{−hV/L}.
  Its random stream is named by `stream` (default ``disturbances[i]``).

Every element also accepts `name` (for logs). Air velocity only acts through the drag force
F_drag = −c |υ − w| (υ − w) with the scenario's `drag_coeff` c (see `scenario.py`); drag is on only
when the schedule has a wind or gust element, so the paper's scenarios stay drag-free.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Final

from vehicle_sim.rng import NormalStream
from vehicle_sim.schema import Node

Vec3 = tuple[float, float, float]
INF: Final = math.inf

TYPES = (
    "paper_force", "paper_moment",
    "force_step", "torque_step", "force_ramp", "torque_ramp", "force_sine", "torque_sine",
    "wind", "gust",
)


class Element:
    """One schedule entry: `add(t, acc)` adds its contribution at time t; `advance()` steps state.

    The additions are written `acc[i] = acc[i] + (x)`, not `acc[i] += x`: compiled, `+=` on a list
    item is a generic (boxed) addition, the spelled-out form a float one (the same double).
    """

    name: str = ""

    def add(self, t: float, acc: list[float]) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def advance(self) -> None:
        """Per-step state update (only stochastic elements have state)."""

    def switch_on_times(self) -> tuple[float, ...]:
        """The times at which this element switches on [s] (the scorer reports the peak error
        after each one)."""
        return ()


@dataclass
class PaperProfile(Element):
    """d_i(t) = a_i sin(ω t_arg)·H(t − t_i), t_arg = t (absolute) or t − t_i (continuous)."""

    offset: int  # 0 force, 3 torque, 6 normalized torque into acc
    scale: float  # m for the normalized force, 1 otherwise
    onsets: Vec3
    amplitude: Vec3
    omega: float
    continuous: bool
    name: str = ""

    def switch_on_times(self) -> tuple[float, ...]:
        return tuple(self.onsets)

    def add(self, t: float, acc: list[float]) -> None:
        t0, t1, t2 = self.onsets
        if t < t0 and t < t1 and t < t2:  # before every onset: nothing (and no sin)
            return
        o, w, k = self.offset, self.omega, self.scale
        a0, a1, a2 = self.amplitude
        # per axis: acc += k a_i sin(ω t_arg)·H(t − t_i), H(0) = 1 (unrolled: 1 kHz hot path)
        if self.continuous:
            if t >= t0:
                acc[o] = acc[o] + (k * a0 * math.sin(w * (t - t0)))
            if t >= t1:
                acc[o + 1] = acc[o + 1] + (k * a1 * math.sin(w * (t - t1)))
            if t >= t2:
                acc[o + 2] = acc[o + 2] + (k * a2 * math.sin(w * (t - t2)))
            return
        sn = math.sin(w * t)
        if t >= t0:
            acc[o] = acc[o] + (k * a0 * sn)
        if t >= t1:
            acc[o + 1] = acc[o + 1] + (k * a1 * sn)
        if t >= t2:
            acc[o + 2] = acc[o + 2] + (k * a2 * sn)


@dataclass
class Window(Element):
    """A vector signal active on [t_start, t_end): step, ramp or sine."""

    offset: int
    shape: str  # "step" | "ramp" | "sine"
    value: Vec3  # step/ramp final value, or sine amplitude
    t_start: float = 0.0
    t_end: float = INF
    duration: float = 0.0  # ramp rise time
    freq_hz: float = 0.0
    phase: float = 0.0
    bias: Vec3 = (0.0, 0.0, 0.0)  # sine offset
    name: str = ""

    def switch_on_times(self) -> tuple[float, ...]:
        return (self.t_start,)

    def add(self, t: float, acc: list[float]) -> None:
        if t < self.t_start or t >= self.t_end:
            return
        o, v = self.offset, self.value
        if self.shape == "step":
            acc[o] = acc[o] + v[0]
            acc[o + 1] = acc[o + 1] + v[1]
            acc[o + 2] = acc[o + 2] + v[2]
        elif self.shape == "ramp":
            f = 1.0 if self.duration <= 0.0 else min(1.0, (t - self.t_start) / self.duration)
            acc[o] = acc[o] + (f * v[0])
            acc[o + 1] = acc[o + 1] + (f * v[1])
            acc[o + 2] = acc[o + 2] + (f * v[2])
        else:
            s = math.sin(2.0 * math.pi * self.freq_hz * (t - self.t_start) + self.phase)
            b = self.bias
            acc[o] = acc[o] + (b[0] + v[0] * s)
            acc[o + 1] = acc[o + 1] + (b[1] + v[1] * s)
            acc[o + 2] = acc[o + 2] + (b[2] + v[2] * s)


@dataclass
class Gust(Element):
    """Dryden-form first-order turbulence per axis (see module docstring), exact discretization."""

    sigma: Vec3
    length_scale: float
    airspeed: float
    dt: float
    rng: NormalStream
    t_start: float = 0.0
    t_end: float = INF
    name: str = ""
    u: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def __post_init__(self) -> None:
        self.a = math.exp(-self.dt * self.airspeed / self.length_scale)  # a = e^{−hV/L}
        self.b = math.sqrt(1.0 - self.a * self.a)
        n = self.rng.three()
        self.u = [self.sigma[i] * n[i] for i in range(3)]  # start in the stationary distribution

    def switch_on_times(self) -> tuple[float, ...]:
        return (self.t_start,)

    def advance(self) -> None:
        a, b, u, s = self.a, self.b, self.u, self.sigma
        n0, n1, n2 = self.rng.three()
        u[0] = a * u[0] + s[0] * b * n0
        u[1] = a * u[1] + s[1] * b * n1
        u[2] = a * u[2] + s[2] * b * n2

    def add(self, t: float, acc: list[float]) -> None:
        if self.t_start <= t < self.t_end:
            u = self.u
            acc[9] = acc[9] + u[0]
            acc[10] = acc[10] + u[1]
            acc[11] = acc[11] + u[2]


class Until(Element):
    """An element switched off at `t_end` (runtime injection of the paper profiles, which have no
    end time). Here, not in `injection`: a compiled class takes no interpreted subclass."""

    def __init__(self, inner: Element, t_end: float) -> None:
        self.inner = inner
        self.t_end = t_end
        self.name = inner.name
        self.offset: int = getattr(inner, "offset", -1)

    def add(self, t: float, acc: list[float]) -> None:
        if t < self.t_end:
            self.inner.add(t, acc)


class Disturbances:
    """The parsed schedule; `evaluate(t, acc)` fills the 12-float accumulator."""

    def __init__(self, elements: list[Element]) -> None:
        self.elements = elements
        self.stateful = [e for e in elements if isinstance(e, Gust)]
        self.has_air = any(isinstance(e, Gust) or (isinstance(e, Window) and e.offset == 9) for e in elements)
        self.has_norm_torque = any(getattr(e, "offset", -1) == 6 for e in elements)

    def advance(self) -> None:
        for e in self.stateful:
            e.advance()

    def switch_on_times(self) -> tuple[float, ...]:
        """Every element's switch-on time after the start, sorted, each once [s]."""
        return tuple(sorted({t for e in self.elements for t in e.switch_on_times() if t > 0.0}))

    def evaluate(self, t: float, acc: list[float]) -> None:
        for i in range(12):
            acc[i] = 0.0
        for e in self.elements:
            e.add(t, acc)


def _window_times(n: Node) -> tuple[float, float]:
    t0 = n.get_float("t_start", 0.0, lo=0.0)
    t1 = n.get_float("t_end", INF, lo=t0, lo_open=True)
    return t0, t1


def parse_element(n: Node, index: int, mass: float, seed: int, dt: float) -> Element:
    """Validate one schedule entry (errors name `disturbances[i].key`)."""
    typ = n.get_str("type", choices=TYPES)
    name = n.get_str("name", "")
    if typ in ("paper_force", "paper_moment"):
        n.reject_unknown({"type", "name", "reading", "onsets", "amplitude", "omega", "start"})
        reading = n.get_str("reading", "normalized", choices=("normalized", "physical"))
        force = typ == "paper_force"
        onsets = n.get_vec("onsets", 3, (10.0, 30.0, 40.0) if force else (10.0, 10.0, 10.0), lo=0.0, scalar_ok=True)
        amp = n.get_vec("amplitude", 3, (1.0, 1.0, 1.0) if force else (0.3, 0.3, 0.5), lo=-1e3, hi=1e3, scalar_ok=True)
        omega = n.get_float("omega", 0.1, lo=0.0, hi=1e4)
        start = n.get_str("start", "absolute", choices=("absolute", "continuous"))
        if force:
            offset, scale = 0, (mass if reading == "normalized" else 1.0)
        else:
            offset, scale = (6 if reading == "normalized" else 3), 1.0
        return PaperProfile(offset, scale, onsets, amp, omega, start == "continuous", name)  # type: ignore[arg-type]
    if typ in ("wind", "gust"):
        if typ == "wind":
            n.reject_unknown({"type", "name", "velocity", "t_start", "t_end"})
            t0, t1 = _window_times(n)
            v = n.get_vec("velocity", 3, lo=-100.0, hi=100.0)
            return Window(9, "step", v, t0, t1, name=name)  # type: ignore[arg-type]
        n.reject_unknown({"type", "name", "sigma", "length_scale", "airspeed", "t_start", "t_end", "stream"})
        t0, t1 = _window_times(n)
        sigma = n.get_vec("sigma", 3, lo=0.0, hi=50.0, scalar_ok=True)
        L = n.get_float("length_scale", 50.0, lo=0.0, hi=1e5, lo_open=True)
        V = n.get_float("airspeed", 5.0, lo=0.0, hi=1e3, lo_open=True)
        sname = n.get_str("stream", f"disturbances[{index}]")
        return Gust(sigma, L, V, dt, NormalStream(seed, sname), t0, t1, name)  # type: ignore[arg-type]
    kind, shape = typ.split("_")
    offset = 0 if kind == "force" else 3
    lim = 1e3
    if shape == "sine":
        n.reject_unknown({"type", "name", "amplitude", "offset", "freq_hz", "phase", "t_start", "t_end"})
        t0, t1 = _window_times(n)
        amp = n.get_vec("amplitude", 3, lo=-lim, hi=lim)
        bias = n.get_vec("offset", 3, (0.0, 0.0, 0.0), lo=-lim, hi=lim)
        f = n.get_float("freq_hz", lo=0.0, hi=1e4)
        ph = n.get_float("phase", 0.0, lo=-1e3, hi=1e3)
        return Window(offset, "sine", amp, t0, t1, freq_hz=f, phase=ph, bias=bias, name=name)  # type: ignore[arg-type]
    allowed = {"type", "name", "value", "t_start", "t_end"} | ({"duration"} if shape == "ramp" else set())
    n.reject_unknown(allowed)
    t0, t1 = _window_times(n)
    v = n.get_vec("value", 3, lo=-lim, hi=lim)
    dur = n.get_float("duration", lo=0.0, hi=1e5) if shape == "ramp" else 0.0
    return Window(offset, shape, v, t0, t1, duration=dur, name=name)  # type: ignore[arg-type]


def parse_disturbances(parent: Node, mass: float, seed: int, dt: float, key: str = "disturbances") -> Disturbances:
    """The schedule list under `key` of `parent`; `mass` is the plant's m (normalized forces)."""
    items = parent.get_list(key)
    return Disturbances([parse_element(parent.item(key, i, v), i, mass, seed, dt) for i, v in enumerate(items)])
