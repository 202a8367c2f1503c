"""A landing campaign on the EKF, in one process (docs/estimation.md, "On the ground").

Each landing: a fresh simulator and autopilot (default sensors `rtk`, EKF), arm and take off to
2 m, then an offboard stream (the ground station's setpoints, as `coax-gcs traj` sends them)
that descends at the landing's descent speed v_d into the ground while it moves at v_h and
turns at r; at touchdown (the gear's first contact) the stream stops moving and turning, as a
pilot who has put the vehicle down does, and keeps pushing down. The grid: v_d ∈ {0.3, 0.6,
0.9, 1.2, 1.5} m/s × v_h ∈ {0, 0.25, 0.5, 0.75, 1.0} m/s × r ∈ {0, 1} rad/s = 50 landings.

Per landing, checked against the brief of issue 28:
- no estimator fault: never diverged, no failsafe STATUSTEXT ("Failsafe: ...") at all;
- landed ("Landed", the land detector) within 1.5 s of the touchdown;
- disarmed COM_DISARM_LAND after landed ("Disarmed: landed for ...");
- the estimate within 0.10 m of the truth horizontally and vertically from the arming (before
  the lift-off) to 5 s after the disarm (max of |Δxy| and |Δz| at every tick); beside it, what
  the touchdown adds (td: the largest change of the error from its value at the touchdown),
  which takes the flight's own error out (the barometer's drift, the receiver's).

Prints one row per landing and the slowest (latest landed detection) case; exit status 1 if
any landing fails a check.

    python bench/landing_campaign.py               # the 50 landings
    python bench/landing_campaign.py --quick       # 6 corners of the grid
    python bench/landing_campaign.py --sensors standard
    python bench/landing_campaign.py --px4-floors  # rtk on PX4's GPS noise (17 of 50 over 10 cm)

On `rtk` the autopilot gets `RTK_TUNING` (EKF2_GPS_P_NOISE 0.01, EKF2_GPS_V_NOISE 0.05), what
a PX4 user of an RTK receiver sets over PX4's defaults (docs/estimation.md, "EKF2 defaults").
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from dataclasses import dataclass
from typing import Any

from autopilot.app import DEFAULT_HOME, build_autopilot
from autopilot.commander import FlightMode
from autopilot.estimation.params import RTK_TUNING
from autopilot.sensors import SensorInput
from simlink.actuation import ActuatorEncoder
from simlink.measurement import MeasurementDecoder
from vehicle_sim.sensor_config import SENSOR_PROFILES
from vehicle_sim.server import DEFAULT_EXCHANGE_HZ, SimLinkCore
from vehicle_sim.sim_config import load_config
from vehicle_sim.simulator import Simulator

VD = (0.3, 0.6, 0.9, 1.2, 1.5)
VH = (0.0, 0.25, 0.5, 0.75, 1.0)
YAW_RATE = (0.0, 1.0)
ALT = 2.0  # [m] take-off height
LANDED_WITHIN = 1.5  # [s] after touchdown
ERR_MAX = 0.10  # [m]
AFTER_DISARM = 5.0  # [s] the error window goes on this long after the disarm
STREAM_HZ = 50.0


@dataclass
class Landing:
    vd: float
    vh: float
    r: float
    touchdown: float = math.nan  # [s] simulated
    landed: float = math.nan
    disarmed: float = math.nan
    err_h: float = 0.0  # [m] max from lift-off to AFTER_DISARM after the disarm
    err_v: float = 0.0
    # what the touchdown adds: the largest change of the estimate's error from its value at the
    # touchdown, touchdown to AFTER_DISARM after the disarm (the flight's own error, e.g. the
    # barometer's drift, taken out) [m]
    td_h: float = 0.0
    td_v: float = 0.0
    fault: str = ""  # a failsafe text or "diverged" ('' : none)
    disarm_expected: float = math.nan  # COM_DISARM_LAND [s]

    @property
    def landed_after(self) -> float:
        return self.landed - self.touchdown

    def failures(self) -> list[str]:
        out = []
        if self.fault:
            out.append(self.fault)
        if not self.landed_after <= LANDED_WITHIN:
            out.append(f"landed {self.landed_after:.2f} s after touchdown")
        if not abs(self.disarmed - self.landed - self.disarm_expected) < 0.05:
            out.append(f"disarmed {self.disarmed - self.landed:.2f} s after landed")
        if not (self.err_h <= ERR_MAX and self.err_v <= ERR_MAX):
            out.append(f"estimate error {self.err_h:.3f} / {self.err_v:.3f} m")
        return out


class _Flight:
    """The two cores exchanging the simulator-link datagrams through memory (as
    sitl_tools.inprocess), stepped tick by tick so the stream and the checks run between."""

    def __init__(self, sensors: str, seed: int, params: dict[str, float] | None = None) -> None:
        self.sim = Simulator(load_config({"sensors": dict(SENSOR_PROFILES[sensors]), "seed": seed}))
        self.core = SimLinkCore(self.sim, DEFAULT_EXCHANGE_HZ, 1, DEFAULT_HOME[2])
        self.parts = build_autopilot(None, "ftdo", None, 500.0, None, speed=0.0, home=DEFAULT_HOME,
                                     estimator="ekf")
        for k, v in (params or {}).items():  # read by the EKF at its first sample (stored params)
            self.parts.registry.set(k, v)
        self.cmdr, self.ap = self.parts.commander, self.parts.core
        self.dec = MeasurementDecoder(SensorInput)
        self.enc = ActuatorEncoder(1)
        self.data = self.core.measurement(force_state=True)
        self.t = 0.0
        self.events: list[tuple[float, str]] = []
        self._sp = None

    def tick(self) -> None:
        m = self.dec.decode(self.data)
        u0, u1, u2, u3, armed = self.ap.on_measurement(m, 0.0)
        ctl = self.enc.encode(m.time_usec, u0, u1, u2, u3, armed)
        self.ap.after_tick(0.0, False)
        sp = self.ap.setpoint
        self.t = m.time_usec * 1e-6
        if sp is not None and sp is not self._sp:  # a tick ran: its events, once
            self._sp = sp
            self.events += [(self.t, e.text) for e in sp.events]
        self.data = self.core.exchange(ctl)

    def until(self, cond, timeout: float) -> None:
        t0 = self.t
        while not cond():
            if self.t - t0 > timeout:
                raise RuntimeError(f"timeout at {self.t:.1f} s; events {self.events[-5:]}")
            self.tick()


def in_contact(sim: Simulator) -> bool:
    """The gear touches the ground: the contact force (the simulator's `landed` is contact at
    rest, later)."""
    return sim.contact_force[2] > 0.0


def _trace(f: _Flight, est: Any) -> None:
    m, ts, d = f.ap.measurement, f.ap.truth_sample, f.cmdr._detector  # noqa: SLF001
    sp = f.ap.setpoint
    print(f"{f.t:7.3f} z {m.pos[2]:+.3f}/{ts.pos[2]:+.3f} vz {m.vel[2]:+.3f}/{ts.vel[2]:+.3f} "
          f"vxy {math.hypot(m.vel[0], m.vel[1]):.2f}/{math.hypot(ts.vel[0], ts.vel[1]):.2f} "
          f"Fc {f.sim.contact_force[2]:5.1f} thr {f.ap.controller.internals.thrust / f.cmdr.hover_thrust:.2f} "
          f"ref_vz {sp.reference.vel[2]:+.2f} stage {int(d.ground_contact)}{int(d.maybe_landed)}"
          f"{int(d.landed)} rest {int(est.status.at_rest)} {f.cmdr.landed_state.name}")


def fly(vd: float, vh: float, r: float, sensors: str = "rtk", seed: int = 1,
        trace: bool = False, params: dict[str, float] | None = None) -> Landing:
    f = _Flight(sensors, seed, params)
    c = f.cmdr
    out = Landing(vd, vh, r, disarm_expected=c.params.get_float("COM_DISARM_LAND"))
    est = f.ap.estimator
    n_ev = 0
    e_td: list[float] = []  # the error (x, y, z) at the touchdown

    def check() -> None:
        nonlocal n_ev
        m, ts = f.ap.measurement, f.ap.truth_sample
        if m is not None and ts is not None:
            e = (m.pos[0] - ts.pos[0], m.pos[1] - ts.pos[1], m.pos[2] - ts.pos[2])
            out.err_h = max(out.err_h, math.hypot(e[0], e[1]))
            out.err_v = max(out.err_v, abs(e[2]))
            if not math.isnan(out.touchdown):
                if not e_td:
                    e_td.extend(e)
                out.td_h = max(out.td_h, math.hypot(e[0] - e_td[0], e[1] - e_td[1]))
                out.td_v = max(out.td_v, abs(e[2] - e_td[2]))
        if est.status.diverged and not out.fault:
            out.fault = "diverged"
        for _t, text in f.events[n_ev:]:
            if text.startswith("Failsafe") and not out.fault:
                out.fault = text
        n_ev = len(f.events)

    # arm once ready (the EKF aligns in ≈ 1.5 s), take off, hold
    f.until(lambda: f.t > 0.5 and not c.arming_refusals(), 10.0)
    assert c.arm().accepted and c.takeoff(ALT).accepted
    f.until(lambda: (check(), c.mode is FlightMode.HOLD)[1], 20.0)  # checked from the arming
    for _ in range(500):
        f.tick()
        check()

    # the stream: from the held point, down at vd (to 1 m below the ground: it keeps pushing),
    # along north at vh, yaw at r; frozen horizontally and in yaw at the touchdown
    m = f.ap.measurement
    x0, y0, z0, psi0 = m.pos[0], m.pos[1], m.pos[2], m.euler[2]
    t0 = f.t
    frozen: tuple[float, float, float] | None = None
    period, next_sp = 1.0 / STREAM_HZ, f.t

    def stream() -> None:
        nonlocal next_sp, frozen
        if f.t < next_sp:
            return
        next_sp += period
        s = f.t - t0
        z = max(z0 - vd * s, -1.0)
        if frozen is None and in_contact(f.sim):
            frozen = (x0 + vh * s, y0, psi0 + r * s)
        if frozen is None:
            c.offboard_setpoint(f.t, pos=(x0 + vh * s, y0, z), vel=(vh, 0.0, -vd if z > -1.0 else 0.0),
                                yaw=psi0 + r * s, yaw_rate=r)
        else:
            c.offboard_setpoint(f.t, pos=(frozen[0], frozen[1], z), vel=(0.0, 0.0, -vd if z > -1.0 else 0.0),
                                yaw=frozen[2], yaw_rate=0.0)

    stream()
    assert c.set_mode(FlightMode.OFFBOARD).accepted
    t_end = math.inf
    while f.t < t_end:
        if f.t - t0 > 60.0:
            raise RuntimeError(f"landing {vd}, {vh}, {r}: not disarmed; events {f.events[-5:]}")
        if c.armed:
            stream()
        f.tick()
        check()
        if trace and f.t - t0 > 0.0 and round(f.t * 500) % 10 == 0:
            _trace(f, est)
        if math.isnan(out.touchdown) and in_contact(f.sim):
            out.touchdown = f.t
        if math.isnan(out.landed) and any(text == "Landed" for _t, text in f.events[-3:]):
            out.landed = f.t
        if math.isnan(out.disarmed) and not c.armed:
            out.disarmed = f.t
            t_end = f.t + AFTER_DISARM
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sensors", default="rtk", choices=("rtk", "standard"))
    ap.add_argument("--quick", action="store_true", help="6 corners of the grid only")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--px4-floors", action="store_true",
                    help="on rtk: PX4's GPS noise defaults, not RTK_TUNING (docs/estimation.md, EKF2 defaults)")
    ap.add_argument("--trace", nargs=3, type=float, metavar=("VD", "VH", "R"),
                    help="fly one landing and print the estimate, the truth and the detector every 20 ms")
    a = ap.parse_args(argv)
    # an RTK receiver is flown with the RTK tuning, as a PX4 user of one sets it (issue 29)
    params = dict(RTK_TUNING) if a.sensors == "rtk" and not a.px4_floors else {}
    if a.trace:
        ld = fly(*a.trace, sensors=a.sensors, seed=a.seed, trace=True, params=params)
        print(ld, ld.failures())
        return 0
    grid = list(itertools.product(VD, VH, YAW_RATE))
    if a.quick:
        grid = [(0.3, 0.0, 0.0), (1.5, 0.0, 0.0), (0.3, 1.0, 1.0), (1.5, 1.0, 1.0), (0.9, 0.5, 0.0),
                (1.5, 1.0, 0.0)]
    w0 = time.perf_counter()
    rows = []
    print(f"{'v_d':>5} {'v_h':>5} {'r':>4} | {'landed after':>12} {'disarm after':>12} "
          f"{'err xy':>7} {'err z':>7} {'td xy':>6} {'td z':>6} | result")
    for i, (vd, vh, r) in enumerate(grid):
        ld = fly(vd, vh, r, a.sensors, a.seed + i, params=params)
        rows.append(ld)
        bad = ld.failures()
        print(f"{vd:5.2f} {vh:5.2f} {r:4.1f} | {ld.landed_after:10.2f} s {ld.disarmed - ld.landed:10.2f} s "
              f"{ld.err_h:7.3f} {ld.err_v:7.3f} {ld.td_h:6.3f} {ld.td_v:6.3f} | "
              f"{'ok' if not bad else '; '.join(bad)}", flush=True)
    slow = max(rows, key=lambda x: x.landed_after if math.isfinite(x.landed_after) else math.inf)
    n_bad = sum(1 for x in rows if x.failures())
    print(f"\n{len(rows)} landings ({a.sensors}), {n_bad} failing a check, "
          f"{time.perf_counter() - w0:.0f} s wall")
    print(f"slowest: v_d {slow.vd} m/s, v_h {slow.vh} m/s, r {slow.r} rad/s: landed "
          f"{slow.landed_after:.2f} s after touchdown; worst estimate error "
          f"{max(x.err_h for x in rows):.3f} m horizontal, {max(x.err_v for x in rows):.3f} m vertical; "
          f"added by the touchdown at most {max(x.td_h for x in rows):.3f} m / {max(x.td_v for x in rows):.3f} m")
    return 1 if n_bad else 0


if __name__ == "__main__":
    sys.exit(main())
