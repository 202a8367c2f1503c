"""The estimator's cost per control tick, and the one-process real-time factor of paper_b_ekf
beside paper_b in the same run (docs/estimation.md, "Cost"; docs/benchmarks.md).

    python bench/estimator_tick.py                 # 20 simulated s of each, 2 runs
    python bench/estimator_tick.py --duration 60 --runs 3

Per-tick cost: `EkfEstimator.update` timed with perf_counter on every exchange of the
paper_b_ekf flight (500 Hz; one EKF prediction every EKF2_PREDICT_US = 10 ms, GPS 10 Hz, mag
100 Hz, baro 50 Hz): mean (what the flight pays: the predictions and fusions are in it),
median (a tick without a prediction) and p99 [µs], and the same for the whole control tick
(as the loop times it: the rows' tick_compute) to put it in proportion. Replayed: the same
flight's inputs (every exchange's `SensorInput` as it reached the estimator) run again through a
fresh estimator in a tight loop, CPU time (`thread_time`) per update, best of 5: the estimator's
own cost, which a loaded machine's preemption does not reach. Real-time factor: simulated
seconds per wall second of `coax-sitl run` in one process, the two scenarios interleaved.
"""

from __future__ import annotations

import argparse
import copy
import math
import statistics
import sys
import time
from typing import Any

from autopilot.loop import ROW_COLUMNS
from sitl_tools.inprocess import run_inprocess
from sitl_tools.scenario import find_scenario, load_scenario, load_scenario_file
from sitl_tools.scenario_pilot import build_scenario_autopilot, scenario_estimator
from vehicle_sim.simulator import Simulator

#: estimator parameters set over the scenario's (--set NAME=VALUE), e.g. EKF2_MAG_TYPE=0
OVERRIDES: dict[str, float] = {}


def _scenario(name: str, duration: float):
    scn = load_scenario_file(find_scenario(name))
    d = copy.deepcopy(scn.data)
    d["duration"] = duration
    if OVERRIDES and isinstance(d.get("estimator"), dict):
        d["estimator"]["params"] = {**(d["estimator"].get("params") or {}), **OVERRIDES}
    d["metrics"] = {"window": [0.25 * duration, duration]}
    return load_scenario(d, scn.file, scn.base_dir)


class TimedEstimator:
    """An estimator stage that times the one it wraps (`EstimatorStage`: name, status, update, set_land_state),
    µs per call appended to `out`. Works on both builds: nothing of the wrapped object changes."""

    def __init__(self, inner: Any, out: list[float], inputs: list[Any] | None = None) -> None:
        self.inner, self.out, self.inputs = inner, out, inputs
        self.name, self.status = inner.name, inner.status

    def update(self, m: Any) -> Any:
        if self.inputs is not None:  # a copy: the estimator writes its estimate into m
            self.inputs.append(copy.copy(m))
        t0 = time.perf_counter()
        r = self.inner.update(m)
        self.out.append((time.perf_counter() - t0) * 1e6)
        return r

    def set_land_state(self, landed: bool, armed: bool) -> None:
        self.inner.set_land_state(landed, armed)


def _fly(name: str, duration: float, time_ticks: bool,
         inputs: list[Any] | None = None) -> tuple[float, list[float], list[float]]:
    """(real-time factor, estimator µs per exchange, control tick µs per exchange); the
    estimator's inputs appended to `inputs` when given (with `time_ticks`)."""
    scn = _scenario(name, duration)
    sim = Simulator(scn.sim_config)
    parts, _ = build_scenario_autopilot(scn)
    core = parts.core
    est_us: list[float] = []
    tick_us: list[float] = []
    on_row = None
    if time_ticks:
        # the loop's estimator stage replaced by a timing wrapper around it (a method assigned
        # over the compiled EkfEstimator's would raise AttributeError: the caller is wrapped)
        core.estimator = TimedEstimator(core.estimator, est_us, inputs)
        # the whole tick as the loop itself times it (datagram in → controls out: the row's
        # tick_compute); the compiled AutopilotCore's methods cannot be wrapped
        k = ROW_COLUMNS.index("tick_compute")

        def on_row(row: tuple) -> None:
            tick_us.append(row[k] * 1e6)
    res = run_inprocess(scn.duration, sim=sim, parts=parts, exchange_hz=scn.exchange_hz,
                        keep_rows=False, on_row=on_row)
    return res.real_time_factor, est_us, tick_us


def _replay(name: str, duration: float, inputs: list[Any], rounds: int = 5,
            gsf: bool = True) -> float:
    """CPU µs per `update` of a fresh estimator fed `inputs` again, best of `rounds`; `gsf`
    False: without the emergency yaw estimator (its cost: the difference)."""
    scn = _scenario(name, duration)
    best = math.inf
    for _ in range(rounds):
        est = scenario_estimator(scn)
        est.gsf_on = gsf
        ms = [copy.copy(m) for m in inputs]
        t0 = time.thread_time()
        for m in ms:
            est.update(m)
        best = min(best, (time.thread_time() - t0) / len(ms) * 1e6)
    return best


def _q(xs: list[float], p: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(p * len(s)))]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds per flight")
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="an estimator parameter over the ekf scenario's (e.g. EKF2_MAG_TYPE=0)")
    a = ap.parse_args(argv)
    for item in a.set:
        name, sep, raw = item.partition("=")
        if not sep:
            ap.error(f"--set {item!r}: expected NAME=VALUE")
        OVERRIDES[name.strip().upper()] = float(raw)
    rtf: dict[str, list[float]] = {"paper_b": [], "paper_b_ekf": []}
    for _ in range(a.runs):
        for name in rtf:
            rtf[name].append(_fly(name, a.duration, time_ticks=False)[0])
    inputs: list[Any] = []
    _, est_us, tick_us = _fly("paper_b_ekf", a.duration, time_ticks=True, inputs=inputs)
    print(f"estimator (ekf) per exchange: mean {statistics.fmean(est_us):.1f} µs, "
          f"median {statistics.median(est_us):.0f} µs, p99 {_q(est_us, 0.99):.0f} µs, max {max(est_us):.0f} µs ({len(est_us)} exchanges)")
    with_gsf = without = math.inf
    for k in range(6):  # alternated, each first in turn, so that the load reaches both alike
        for on in ((True, False) if k % 2 == 0 else (False, True)):
            us = _replay('paper_b_ekf', a.duration, inputs, rounds=1, gsf=on)
            if on:
                with_gsf = min(with_gsf, us)
            else:
                without = min(without, us)
    print(f"estimator (ekf) replayed: {with_gsf:.1f} µs CPU per update (best of 6, "
          f"{len(inputs)} updates); without the GSF {without:.1f} µs: ×{with_gsf / without:.2f}")
    print(f"whole control tick on the ekf: median {statistics.median(tick_us):.0f} µs, "
          f"p99 {_q(tick_us, 0.99):.0f} µs")
    for name, v in rtf.items():
        print(f"{name}: one-process real-time factor median {statistics.median(v):.2f}× "
              f"(runs: {', '.join(f'{x:.2f}' for x in v)})")
    b, e = statistics.median(rtf["paper_b"]), statistics.median(rtf["paper_b_ekf"])
    print(f"paper_b_ekf / paper_b: {e / b:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
