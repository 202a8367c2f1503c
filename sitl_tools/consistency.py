"""Filter consistency: the normalized estimation error squared (NEES) of the EKF's position and
velocity against the simulator's truth (docs/estimation.md, "Consistency").

Why in-process: the covariance is the filter's own P (22×22, at the fusion horizon), which no log
row carries; the one-process run (`sitl_tools.runner.run_one_process`'s flight, the same
autopilot path) lets a row hook read it beside the plant's truth at every tick.

Per control tick k, with the filter's state x̂ at its fusion horizon t_h = kf.t (the newest time
all its delayed measurements are fused to) and the truth x(t_h) linearly interpolated from the
truth of the last ticks:
    ε_p = e_pᵀ P_pp⁻¹ e_p,  e_p = p̂ − p(t_h)   (3 dof)
    ε_v = e_vᵀ P_vv⁻¹ e_v,  e_v = v̂ − v(t_h)   (3 dof)
averaged over the scenario's metrics window. For a consistent filter E[ε] = 3. The ticks of one
flight are not independent (the GPS error is correlated over a minute), so the bounds are taken
over seeds: a run's time-averaged ε̄ is one sample of mean 3 whose variance is at most that of
a single χ²(3) sample (averaging correlated samples of one marginal cannot add variance), so the
mean of ε̄ over N independent seeds lies inside the two-sided 95 % bounds of χ²(3N)/N (`bounds`)
for a consistent filter; a conservative test (the bounds are wider than the runs' spread needs).
Also the horizontal σ the filter reports (ESTIMATOR_STATUS's pos_horiz_accuracy, √(P_xx + P_yy))
against the actual horizontal error RMS, as docs/estimation.md's overconfidence figure.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from sitl_tools.scenario import Scenario

#: error-state indices of δv and δp in the EKF (autopilot.estimation.ekf_core: VE, PO)
VE, PO = 3, 6


def bounds(n_runs: int, dof: int = 3, level: float = 0.95) -> tuple[float, float]:
    """Two-sided `level` bounds of the mean of `n_runs` independent `dof`-dof NEES samples:
    χ²(dof·n)/n quantiles at (1 − level)/2 and (1 + level)/2."""
    from scipy.stats import chi2

    k = dof * n_runs
    a = (1.0 - level) / 2.0
    return float(chi2.ppf(a, k)) / n_runs, float(chi2.ppf(1.0 - a, k)) / n_runs


@dataclass
class NeesRun:
    """One flight's time-averaged NEES and σ figures over the metrics window."""

    nees_pos: float
    nees_vel: float
    samples: int
    sigma_h_m: float  # mean reported horizontal σ √(P_xx + P_yy)
    err_h_rms_m: float  # actual horizontal error RMS of the horizon state
    sigma_v_mps: float  # mean reported horizontal velocity σ
    err_vh_rms_mps: float
    parts: dict[str, float]  # diagnostics: the horizontal (2 dof) and vertical (1 dof) NEES apart
    metrics: dict[str, Any]

    def as_dict(self) -> dict[str, Any]:
        return {"nees_pos": self.nees_pos, "nees_vel": self.nees_vel, "samples": self.samples,
                "sigma_h_m": self.sigma_h_m, "err_h_rms_m": self.err_h_rms_m,
                "sigma_vh_mps": self.sigma_v_mps, "err_vh_rms_mps": self.err_vh_rms_mps, **self.parts}


class _Truth:
    """The truth of the last ticks (t, pos, vel), interpolated at the filter's horizon."""

    def __init__(self, keep: int = 400) -> None:
        self.buf: deque[tuple[float, np.ndarray]] = deque(maxlen=keep)

    def add(self, t: float, pv: np.ndarray) -> None:
        self.buf.append((t, pv))

    def at(self, t: float) -> np.ndarray | None:
        b = self.buf
        if not b or t < b[0][0] - 1e-9 or t > b[-1][0] + 1e-9:
            return None
        for i in range(len(b) - 1, -1, -1):  # the horizon is near the newest entries
            t0, x0 = b[i]
            if t0 <= t + 1e-12:
                if i + 1 == len(b) or t0 >= t - 1e-12:
                    return x0
                t1, x1 = b[i + 1]
                return x0 + (x1 - x0) * ((t - t0) / (t1 - t0))
        return None


def nees_flight(scn: Scenario) -> NeesRun:
    """Fly `scn` in one process on its EKF and average the NEES over its metrics window.

    The flight is `run_one_process`'s (the same autopilot build and in-process link); the hook
    only reads the estimator (no attribute of a compiled object is written)."""
    from sitl_tools.inprocess import run_inprocess
    from sitl_tools.runner import _score, _trim, crash_fields
    from sitl_tools.scenario_pilot import build_scenario_autopilot
    from vehicle_sim.simulator import Simulator

    if scn.estimator.type != "ekf":
        raise ValueError(f"{scn.name}: NEES needs the ekf estimator, not {scn.estimator.type!r}")
    sim = Simulator(scn.sim_config)
    parts, _mon = build_scenario_autopilot(scn)
    est: Any = parts.core.estimator
    truth = _Truth()
    t0, t1 = scn.metrics.window
    rows: list[tuple] = []
    acc = {"p": 0.0, "v": 0.0, "n": 0, "sh": 0.0, "eh": 0.0, "sv": 0.0, "ev": 0.0,
           "nees_pos_h": 0.0, "nees_pos_z": 0.0, "nees_vel_h": 0.0, "nees_vel_z": 0.0}
    truth_row = sim.truth_row

    def on_row(row: tuple) -> None:
        tr = truth_row()
        rows.append(row + tr)
        t = row[0]
        truth.add(t, np.array(tr[0:6], dtype=float))
        if not (t0 - 1e-9 <= t <= t1 + 1e-9) or not est.status.initialised:
            return
        kf = est.kf  # (rebuilt when the filter starts: read it at every tick)
        x = truth.at(kf.t)
        if x is None:
            return
        P = kf.P
        ep = np.array(kf.p, dtype=float) - x[0:3]
        ev = np.array(kf.v, dtype=float) - x[3:6]
        Ppp = P[PO:PO + 3, PO:PO + 3]
        Pvv = P[VE:VE + 3, VE:VE + 3]
        acc["p"] += float(ep @ np.linalg.solve(Ppp, ep))
        acc["v"] += float(ev @ np.linalg.solve(Pvv, ev))
        acc["n"] += 1
        acc["nees_pos_h"] += float(ep[0:2] @ np.linalg.solve(Ppp[0:2, 0:2], ep[0:2]))
        acc["nees_pos_z"] += float(ep[2] ** 2 / Ppp[2, 2])
        acc["nees_vel_h"] += float(ev[0:2] @ np.linalg.solve(Pvv[0:2, 0:2], ev[0:2]))
        acc["nees_vel_z"] += float(ev[2] ** 2 / Pvv[2, 2])
        acc["sh"] += math.sqrt(max(P[PO, PO] + P[PO + 1, PO + 1], 0.0))
        acc["eh"] += ep[0] ** 2 + ep[1] ** 2
        acc["sv"] += math.sqrt(max(P[VE, VE] + P[VE + 1, VE + 1], 0.0))
        acc["ev"] += ev[0] ** 2 + ev[1] ** 2

    res = run_inprocess(scn.duration, sim=sim, parts=parts, exchange_hz=scn.exchange_hz,
                        keep_rows=False, on_row=on_row)
    m = _score(scn, _trim(rows, scn.duration), res.wall_time)
    m.update(crash_fields(sim))
    n = int(acc["n"])
    nan = math.nan
    return NeesRun(
        nees_pos=acc["p"] / n if n else nan, nees_vel=acc["v"] / n if n else nan, samples=n,
        sigma_h_m=acc["sh"] / n if n else nan, err_h_rms_m=math.sqrt(acc["eh"] / n) if n else nan,
        sigma_v_mps=acc["sv"] / n if n else nan, err_vh_rms_mps=math.sqrt(acc["ev"] / n) if n else nan,
        parts={k: acc[k] / n if n else nan for k in ("nees_pos_h", "nees_pos_z", "nees_vel_h", "nees_vel_z")},
        metrics=m)


__all__ = ["NeesRun", "bounds", "nees_flight"]
