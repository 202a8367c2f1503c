"""One-process mode: the simulator core and the autopilot core in one process, exchanging the same
encoded simulator-link datagrams through memory instead of UDP.

Why: headless runs (scenario runner, sweeps, benchmarks) without sockets or a second process,
with the same flight as over UDP lockstep: the same `SimLinkCore`, `AutopilotCore`, encoders and
decoders run in the same order, so the trajectories agree to the last bit.

    result = run_inprocess(duration=30.0, script="t=0 arm; t=0.5 takeoff 2; t=20 land")
    z = result.column("pos_z")

`run_inprocess` returns the per-tick rows (`autopilot.loop.ROW_COLUMNS`) and can also write the
flight logs as the autopilot process does (`log_dir`).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from autopilot.app import DEFAULT_HOME, build_autopilot
from autopilot.flightlog import FlightLog
from autopilot.loop import ROW_COLUMNS
from autopilot.parts import AutopilotParts
from autopilot.sensors import SensorInput
from autopilot.ulog.topics import flight_topics
from simlink.actuation import ActuatorEncoder
from simlink.measurement import MeasurementDecoder
from simlink.ports import endpoints
from simlink.realtime import quiet_gc
from vehicle_sim.server import DEFAULT_EXCHANGE_HZ, SimLinkCore
from vehicle_sim.sim_config import SimConfig, load_config, load_sim_config
from vehicle_sim.simulator import Simulator

log = logging.getLogger(__name__)


@dataclass
class InprocessResult:
    """Rows of every control tick, plus the cores for inspection after the run."""

    columns: tuple[str, ...]
    rows: list[tuple] = field(default_factory=list)
    sim_time: float = 0.0  # simulated seconds run
    wall_time: float = 0.0  # wall seconds taken
    exchanges: int = 0
    sim: Simulator | None = None
    autopilot: AutopilotParts | None = None
    log_paths: list[tuple[str, str]] = field(default_factory=list)

    def column(self, name: str) -> list[Any]:
        i = self.columns.index(name)
        return [r[i] for r in self.rows]

    @property
    def real_time_factor(self) -> float:
        return self.sim_time / self.wall_time if self.wall_time > 0 else float("inf")


def _sim_config(scenario: str | dict | SimConfig | None, seed: int | None) -> SimConfig:
    if isinstance(scenario, SimConfig):
        return scenario
    if isinstance(scenario, dict):
        d = dict(scenario)
        if seed is not None:
            d["seed"] = seed
        return load_config(d)
    return load_sim_config(scenario, seed)


def run_inprocess(
    duration: float,
    script: str | list | None = None,
    scenario: str | dict | SimConfig | None = None,
    *,
    seed: int | None = None,
    controller: str = "ftdo",
    gains: str | dict | None = None,
    vehicle: str | None = None,
    rate_hz: float = 500.0,
    exchange_hz: float = DEFAULT_EXCHANGE_HZ,
    instance: int = 0,
    home: tuple[float, float, float] = DEFAULT_HOME,
    log_dir: str | None = None,
    keep_rows: bool = True,
    on_row: Callable[[tuple], None] | None = None,
    parts: AutopilotParts | None = None,
    sim: Simulator | None = None,
) -> InprocessResult:
    """Fly `duration` simulated seconds (or until the script's ``quit``) in this process.

    The arguments mirror `coax-sim` (scenario, seed, exchange rate, home) and `coax-autopilot`
    (script, controller, gains, vehicle, rate). `on_row` is called with each tick's row.
    `parts` replaces the autopilot built from those arguments (scenario runs bring their own
    commander, see `sitl_tools.scenario_pilot`), `sim` the simulator built from `scenario` (so
    that `on_row` can read the plant's truth, e.g. `sim.disturbance`, at each tick).
    """
    ep = endpoints(instance)
    if sim is None:
        sim = Simulator(_sim_config(scenario, seed))
    sim_core = SimLinkCore(sim, exchange_hz, ep.sysid, home[2], home)
    if parts is None:
        parts = build_autopilot(vehicle, controller, gains, rate_hz, script, speed=0.0, home=home)
    ap = parts.core
    dec = MeasurementDecoder(SensorInput)
    enc = ActuatorEncoder(ep.sysid)
    flog = FlightLog(log_dir, ep.sysid, csv=True, ulog=flight_topics(parts)) if log_dir is not None else None
    res = InprocessResult(ROW_COLUMNS, sim=sim, autopilot=parts)
    perf = time.perf_counter
    t_end_usec = int(round(duration * 1e6))
    want = keep_rows or on_row is not None or flog is not None
    with quiet_gc():
        w_start = perf()
        _loop(res, sim_core, ap, dec, enc, flog, t_end_usec, want, keep_rows, on_row)
        res.wall_time = perf() - w_start
    res.sim_time = sim.t
    res.exchanges = sim_core.exchanges
    if flog is not None:
        flog.close()
        res.log_paths = list(flog.paths)
    return res


def _loop(res: InprocessResult, sim_core: SimLinkCore, ap: Any, dec: MeasurementDecoder,
          enc: ActuatorEncoder, flog: FlightLog | None, t_end_usec: int, want: bool,
          keep_rows: bool, on_row: Callable[[tuple], None] | None) -> None:
    rows = res.rows
    perf = time.perf_counter
    on_measurement = ap.on_measurement
    after_tick = ap.after_tick
    decode = dec.decode
    encode = enc.encode
    exchange = sim_core.exchange
    data = sim_core.measurement(force_state=True)  # what the server sends a new autopilot
    while True:
        m = decode(data)
        if m is None:  # cannot happen with SimLinkCore's datagrams; guard against a silent stall
            raise RuntimeError("simulator datagram without HIL_SENSOR")
        if m.time_usec >= t_end_usec:
            break
        w = perf()
        u0, u1, u2, u3, armed = on_measurement(m, w)
        ctl = encode(m.time_usec, u0, u1, u2, u3, armed)
        row = after_tick(perf(), want)
        if row is not None:
            if keep_rows:
                rows.append(row)
            if on_row is not None:
                on_row(row)
            if flog is not None:
                flog.on_tick(row, armed, w)
        if ap.quit_requested:
            break
        nxt = exchange(ctl)
        if nxt is None:
            raise RuntimeError(f"simulator refused the controls for t={m.time_usec} µs")
        data = nxt
