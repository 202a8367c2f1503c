"""Disturbances injected into a running simulation over MAVLink: the simulator as its own
MAVLink component.

Path: ``coax-sim`` listens on its simulator-link port (UDP 4560 + N). Besides the autopilot's
lockstep traffic it accepts, from any other address, ``COMMAND_LONG`` addressed to its own
component — system N + 1, component 191 (``MAV_COMP_ID_ONBOARD_COMPUTER``, the simulator's id on
that link) or broadcast 0 — and answers each with a ``COMMAND_ACK`` from (N + 1, 191) to the
sender (plus a ``STATUSTEXT`` saying what changed or why it was refused). Two commands:
``MAV_CMD_USER_1`` "inject disturbance" (below) and ``MAV_CMD_USER_2`` "inject failure"
(`vehicle_sim.failure_command`); any other command gets ``MAV_RESULT_UNSUPPORTED``. ``coax-gcs disturb`` is the client; any MAVLink tool can send it.

``MAV_CMD_USER_1`` (31010), "inject disturbance" (vectors in MAVLink frames: NED world for
forces and wind, FRD body for torques; converted to the simulator's NWU/FLU here):

=======  ==================================================================================
param1   kind: 0 off (remove every injected element; param2 = 1 also removes the scenario's
         own schedule), 1 force step, 2 torque step, 3 force sine, 4 torque sine,
         5 wind (air velocity), 6 gust (Dryden-form turbulence), 7 the paper's force profile,
         8 the paper's moment profile
param2-4 the vector: force [N] (world NED), torque [N·m] (body FRD), wind velocity [m/s]
         (NED, where the air moves to), gust σ per axis [m/s], paper amplitudes (F̄ [m/s²] /
         Γ̄ [rad/s²] per axis, NED signs; the paper's own profile is (1, −1, −1) / (0.3, −0.3, −0.5))
param5   sine frequency [Hz]; paper ω [rad/s] (NaN = 0.1); gust length scale L [m] (NaN = 50)
param6   duration [s] (NaN or 0 = until "off")
param7   start delay [s] after the simulated time the command arrives (NaN = 0)
=======  ==================================================================================

The paper's profiles are injected in the normalized reading with a continuous start
(d_i = a_i sin(ω(t − t_i))·H(t − t_i), no jump at the onset); the force profile keeps the paper's
stagger of its onsets (x at the start, y 20 s and z 30 s later, as 10/30/40 s in
docs/model.md#disturbances) and the moment profile starts on all axes at once. Injected elements
add to the scenario's schedule.
"""

from __future__ import annotations

import logging
import math

from pymavlink.dialects.v20 import common as mavlink

from simlink.frames import vec_flip
from simlink.injection import (  # the command's encoding: the contract's (ground stations send it)
    CMD_DISTURB,
    CMD_FAILURE,
    FORCE_SINE,
    FORCE_STEP,
    GUST,
    KIND_NAMES,
    OFF,
    PAPER_FORCE,
    PAPER_MOMENT,
    SIM_COMPID,
    TORQUE_SINE,
    TORQUE_STEP,
    WIND,
)
from vehicle_sim.disturbances import INF, Disturbances, Element, Gust, PaperProfile, Until, Window
from vehicle_sim.failure_command import TYPE_OF_KIND, FailureCommand, FailureRefused
from vehicle_sim.rng import NormalStream

log = logging.getLogger(__name__)
M = mavlink

LIMIT = 1e3  # |vector component| bound, as in the scenario schedule
PAPER_FORCE_STAGGER = (0.0, 20.0, 30.0)  # onsets 10/30/40 s relative to the first (docs/model.md)


_ASCII = (("σ", "sigma"), ("≤", "<="), ("ω", "omega"), ("·", "*"), ("−", "-"), ("τ", "tau"),
          ("δ", "delta"), ("π", "pi"))


class InjectError(ValueError):
    pass


def _opt(v: float, default: float) -> float:
    return default if math.isnan(v) else v


class DisturbanceInjector:
    """Turns "inject disturbance" commands into schedule elements of a `Simulator`."""

    def __init__(self, sim, sysid: int = 1) -> None:
        self.sim = sim
        self.sysid = sysid
        self.base: list[Element] = list(sim.dist.elements)
        self.injected: list[Element] = []
        self.count = 0
        self.failures = FailureCommand(sim)  # MAV_CMD_USER_2
        self._mav = M.MAVLink(None, srcSystem=sysid, srcComponent=SIM_COMPID)
        self._parser = M.MAVLink(None)
        self._parser.robust_parsing = True

    # ------------------------------------------------------------------ the schedule
    def element(self, kind: int, p: tuple[float, ...]) -> Element:
        """One schedule element from the command's param2..param7 (see module doc)."""
        if not 0 < kind < len(KIND_NAMES):
            raise InjectError(f"kind {kind} is not one of 0..8 ({', '.join(KIND_NAMES)})")
        vec = (p[0], p[1], p[2])
        if kind in (FORCE_STEP, TORQUE_STEP, FORCE_SINE, TORQUE_SINE, WIND, GUST, PAPER_FORCE,
                    PAPER_MOMENT):
            for v in vec:
                if not (math.isfinite(v) and abs(v) <= LIMIT):
                    raise InjectError(f"vector {vec} must be finite with |components| ≤ {LIMIT:g}")
        dur = _opt(p[4], 0.0)
        delay = _opt(p[5], 0.0)
        if not (math.isfinite(dur) and dur >= 0 and math.isfinite(delay) and delay >= 0):
            raise InjectError(f"duration {p[4]} and delay {p[5]} must be ≥ 0")
        t0 = self.sim.t + delay
        t1 = t0 + dur if dur > 0 else INF
        v = vec_flip(vec)  # NED → NWU (world), FRD → FLU (body): (x, −y, −z)
        name = f"inject[{self.count}] {KIND_NAMES[kind]}"
        if kind in (FORCE_STEP, TORQUE_STEP):
            return Window(0 if kind == FORCE_STEP else 3, "step", v, t0, t1, name=name)
        if kind in (FORCE_SINE, TORQUE_SINE):
            f = p[3]
            if not (math.isfinite(f) and 0 < f <= 100):
                raise InjectError(f"sine frequency {f} Hz must be in (0, 100]")
            return Window(0 if kind == FORCE_SINE else 3, "sine", v, t0, t1, freq_hz=f, name=name)
        if kind == WIND:
            return Window(9, "step", v, t0, t1, name=name)
        if kind == GUST:
            L = _opt(p[3], 50.0)
            if not (math.isfinite(L) and 0 < L <= 1e5):
                raise InjectError(f"gust length scale {L} m must be in (0, 1e5]")
            sigma = (abs(vec[0]), abs(vec[1]), abs(vec[2]))  # σ per axis, sign-free
            if max(sigma) > 50:
                raise InjectError(f"gust σ {sigma} m/s must be ≤ 50")
            return Gust(sigma, L, 5.0, self.sim.dt, NormalStream(self.sim.cfg.seed, name), t0, t1,
                        name)
        if kind in (PAPER_FORCE, PAPER_MOMENT):
            w = _opt(p[3], 0.1)
            if not (math.isfinite(w) and 0 <= w <= 1e4):
                raise InjectError(f"paper ω {w} rad/s must be in [0, 1e4]")
            if kind == PAPER_FORCE:  # normalized reading: F_ext = m F̄ext
                on = tuple(t0 + s for s in PAPER_FORCE_STAGGER)
                el: Element = PaperProfile(0, self.sim.mass, on, v, w, True, name)  # type: ignore[arg-type]
            else:  # Γ̄ext, applied by the plant as M_true(η) Γ̄ext
                el = PaperProfile(6, 1.0, (t0, t0, t0), v, w, True, name)
            if t1 < INF:
                return Until(el, t1)
            return el
        raise InjectError(f"kind {kind} is not one of 0..8 ({', '.join(KIND_NAMES)})")

    def apply(self, kind: int, p: tuple[float, ...]) -> str:
        """Change the schedule; returns what was done (for the STATUSTEXT)."""
        sim = self.sim
        if kind == OFF:
            self.injected.clear()
            if p[0] == 1.0:
                self.base = []
            what = "disturbances off" + (" (scenario schedule too)" if p[0] == 1.0 else "")
        else:
            el = self.element(kind, p)
            self.injected.append(el)
            self.count += 1
            what = f"{el.name} from t={_start(el):.2f} s"
        sim.set_disturbances(Disturbances(self.base + self.injected))
        log.info("%s (t=%.3f s)", what, sim.t)
        return what

    # ------------------------------------------------------------------ MAVLink
    def handle(self, data: bytes) -> list[bytes]:
        """A datagram from a ground tool → the reply datagrams (COMMAND_ACK, STATUSTEXT)."""
        try:
            msgs = self._parser.parse_buffer(data) or []
        except M.MAVError:
            return []
        out: list[bytes] = []
        for m in msgs:
            if m.get_type() != "COMMAND_LONG":
                continue
            if m.target_system not in (0, self.sysid) or m.target_component not in (0, SIM_COMPID):
                continue
            p = (m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)
            result, text = self._run(m.command, m.param1, p)
            src = (m.get_srcSystem(), m.get_srcComponent())
            out.append(self._pack(M.MAVLink_command_ack_message(m.command, result, 0, 0, *src)))
            if text:
                sev = M.MAV_SEVERITY_INFO if result == M.MAV_RESULT_ACCEPTED else M.MAV_SEVERITY_WARNING
                out.extend(self._text(sev, text))
        return out

    def _run(self, command: int, p1: float, p: tuple[float, ...]) -> tuple[int, str]:
        """One command → (MAV_RESULT, STATUSTEXT text); only our two commands are supported."""
        if command == CMD_DISTURB:
            what, n, apply = "disturb", len(KIND_NAMES) - 1, self.apply
        elif command == CMD_FAILURE:
            what, n, apply = "failure", len(TYPE_OF_KIND) - 1, self.failures.apply
        else:
            return M.MAV_RESULT_UNSUPPORTED, ""
        if not math.isfinite(p1) or p1 != int(p1):
            return M.MAV_RESULT_DENIED, f"{what}: kind {p1} is not 0..{n}"
        try:
            return M.MAV_RESULT_ACCEPTED, apply(int(p1), p)
        except (InjectError, FailureRefused) as e:
            return M.MAV_RESULT_DENIED, f"{what} refused: {e}"
        except Exception as e:  # never let a ground tool stop the simulation
            log.exception("%s command failed", what)
            return M.MAV_RESULT_FAILED, f"{what} failed: {e}"

    def _text(self, severity: int, text: str) -> list[bytes]:
        """STATUSTEXT in 50-byte chunks sharing one id (MAVLink 2 chunking) when longer."""
        for a, b in _ASCII:  # STATUSTEXT is char[50]: pymavlink decodes it as ASCII
            text = text.replace(a, b)
        raw = text.encode("ascii", "replace")[:400]
        chunks = [raw[i:i + 50] for i in range(0, len(raw), 50)] or [b""]
        if len(chunks) == 1:
            return [self._pack(M.MAVLink_statustext_message(severity, chunks[0]))]
        self._text_id = getattr(self, "_text_id", 0) % 65535 + 1
        return [self._pack(M.MAVLink_statustext_message(severity, c, self._text_id, k))
                for k, c in enumerate(chunks)]

    def _pack(self, msg) -> bytes:
        buf = msg.pack(self._mav)
        self._mav.seq = (self._mav.seq + 1) & 0xFF
        return buf


def _start(el: Element) -> float:
    inner = getattr(el, "inner", el)
    if hasattr(inner, "t_start"):
        return inner.t_start
    return min(getattr(inner, "onsets", (0.0,)))
