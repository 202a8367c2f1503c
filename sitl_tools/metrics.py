"""Flight metrics from a per-tick table (the autopilot's log columns plus the plant's truth).

Why a table of columns: the same function scores a run in one process, over UDP, a sweep member
or a CSV log read back from disk, so `coax-sitl run --processes` and the one-process run agree
by construction once their tables agree.

Definitions (e = ξ − ξd with ξ the TRUE position when the table has it, else the measured one):
- `rms_error_m` [x, y, z]: √(mean eᵢ²) over the metrics window [t0, t1];
- `max_error_m`: max ‖e‖ over the window; `max_error_axes_m`: max |eᵢ| per axis there;
- `settling_time_s`: the first time after which ‖e‖ stays inside `settle_band` until the end of
  the run (null if it never does, or the run diverged);
- `peak_after_onset`: for each disturbance switch-on time t_k of the scenario, the largest ‖e‖
  from t_k to the next onset (or the end of the run) and when it happened: the transient an
  onset causes, which a window starting later leaves out;
- `max_tilt_rad`: max over the run of the true tilt acos(cos φ cos θ);
- `saturation_fraction`: share of the run's control ticks with any mixer limit flag;
- `diverged`: the run stopped early (the monitor's reason) or has non-finite values;
- `disturbance_estimate_rms`: RMS of ϑ1 − F̄ext [m/s²] and ϑ2 − Γ̄ext [rad/s²] over the window,
  per axis, against the disturbance the simulator injected (null where the controller has no
  estimate or the table has no truth). ϑ1, ϑ2 estimate the *lumped* disturbance, so a model
  mismatch (ΔJ, Σ Γa/m) shows up here as well (docs/controller.md, "The two FTDOs");
- `horizontal_error_p95_m`: the 95th percentile over the window of the horizontal ‖e‖ (hover
  scenarios on a noisy GPS: `hover_gps`);
- `estimate_error_rms`: RMS over the window of what the controller flew on minus the truth:
  {position_m [x, y, z], velocity_mps [x, y, z], attitude_rad [φ, θ, ψ] (wrapped)}; null without
  truth columns. With the `ekf` estimator it is the estimate's error (docs/estimation.md), with
  `truth` the sensor noise of the state sample (0 when off);
- `crashed`, `crash_time_s`, `crash_reason` (added by `sitl_tools.runner` from the plant, not
  from the table): an impact or a tip-over at the ground (docs/model.md#ground-contact-ours);
- `wall_time_s`, `realtime_factor`: the flight's wall seconds, from the first exchange to the
  last (with `--processes`, as the pilot process measures it: the start-up of the two processes
  is not flight time), and simulated seconds per wall second.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from sitl_tools.scenario import MetricsSpec

AX = ("x", "y", "z")
TRUTH_COLUMNS: tuple[str, ...] = (
    *(f"true_pos_{a}" for a in AX), *(f"true_vel_{a}" for a in AX),
    "true_roll", "true_pitch", "true_yaw",
    *(f"fbar_{a}" for a in AX), *(f"gbar_{a}" for a in AX),
)
SAT_COLUMNS = ("sat_thr_hi", "sat_thr_lo", "sat_roll", "sat_pitch", "sat_yaw")


def _col(cols: Mapping[str, Sequence[float]], name: str) -> np.ndarray:
    return np.asarray(cols[name], dtype=float)


def _rms(x: np.ndarray) -> float:
    return float(math.sqrt(float(np.mean(x * x)))) if x.size else math.nan


def position_error(cols: Mapping[str, Sequence[float]]) -> np.ndarray:
    """(n, 3) array of ξ − ξd, true position if known."""
    src = "true_pos" if "true_pos_x" in cols else "pos"
    return np.stack([_col(cols, f"{src}_{a}") - _col(cols, f"ref_pos_{a}") for a in AX], axis=1)


def settling_time(t: np.ndarray, err_norm: np.ndarray, band: float) -> float | None:
    """First time after which ‖e‖ ≤ band for the rest of the record."""
    outside = np.nonzero(~(err_norm <= band))[0]
    if outside.size == 0:
        return float(t[0]) if t.size else None
    last = int(outside[-1])
    if last + 1 >= t.size:
        return None
    return float(t[last + 1])


def peaks_after_onsets(t: np.ndarray, err_norm: np.ndarray,
                       onsets: Sequence[float]) -> list[dict[str, float | None]]:
    """[{onset_s, max_error_m, at_s}] for each onset: max ‖e‖ on [t_k, t_k+1) (None past the run)."""
    out: list[dict[str, float | None]] = []
    ends = [*onsets[1:], math.inf] if onsets else []
    for t0, t1 in zip(onsets, ends, strict=True):
        idx = np.nonzero((t >= t0 - 1e-9) & (t < t1 - 1e-9))[0]
        seg = err_norm[idx]
        if seg.size == 0 or not np.all(np.isfinite(seg)):
            out.append({"onset_s": t0, "max_error_m": None, "at_s": None})
            continue
        k = int(np.argmax(seg))
        out.append({"onset_s": t0, "max_error_m": float(seg[k]), "at_s": float(t[idx[k]])})
    return out


def compute_metrics(cols: Mapping[str, Sequence[float]], spec: MetricsSpec, *,
                    has_estimates: bool = True, stopped: str = "", wall_time: float = math.nan,
                    sim_time: float | None = None) -> dict[str, Any]:
    """The run's metrics (see the module docstring); `stopped` is why the run ended early."""
    t = _col(cols, "t")
    e = position_error(cols)
    en = np.linalg.norm(e, axis=1) if e.size else np.zeros(0)
    t0, t1 = spec.window
    w = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    finite = bool(np.all(np.isfinite(e)))
    diverged = bool(stopped) or not finite
    ew = e[w]
    period = float(t[1] - t[0]) if t.size > 1 else 0.0
    full_window = bool(t.size and t[-1] + period >= t1 - 1e-9) and not diverged
    if "true_roll" in cols:
        phi, th = _col(cols, "true_roll"), _col(cols, "true_pitch")
    else:
        phi, th = _col(cols, "roll"), _col(cols, "pitch")
    tilt = np.arccos(np.clip(np.cos(phi) * np.cos(th), -1.0, 1.0))
    sat = np.zeros(t.size, dtype=bool)
    for c in SAT_COLUMNS:
        sat |= _col(cols, c) != 0
    est: dict[str, list[float]] | None = None
    if has_estimates and "fbar_x" in cols and w.any():
        est = {
            "force_mps2": [_rms(_col(cols, f"theta1_{a}")[w] - _col(cols, f"fbar_{a}")[w]) for a in AX],
            "moment_radps2": [_rms(_col(cols, f"theta2_{a}")[w] - _col(cols, f"gbar_{a}")[w]) for a in AX],
        }
    sim_t = float(t[-1]) if sim_time is None and t.size else (sim_time or 0.0)
    est_err: dict[str, list[float]] | None = None
    need = [f"{p}{n}" for n in (*(f"pos_{a}" for a in AX), *(f"vel_{a}" for a in AX), "roll", "pitch", "yaw")
            for p in ("", "true_")]
    if all(c in cols for c in need) and w.any():
        def err(a: str, b: str, wrap: bool = False) -> float:
            d = _col(cols, a)[w] - _col(cols, b)[w]
            return _rms(np.remainder(d + math.pi, 2.0 * math.pi) - math.pi if wrap else d)
        est_err = {
            "position_m": [err(f"pos_{a}", f"true_pos_{a}") for a in AX],
            "velocity_mps": [err(f"vel_{a}", f"true_vel_{a}") for a in AX],
            "attitude_rad": [err(n, f"true_{n}", wrap=True) for n in ("roll", "pitch", "yaw")],
        }
    return {
        "rms_error_m": [_rms(ew[:, i]) for i in range(3)] if ew.size else [math.nan] * 3,
        "max_error_m": float(np.max(en[w])) if w.any() else math.nan,
        "max_error_axes_m": [float(np.max(np.abs(ew[:, i]))) for i in range(3)] if ew.size else [math.nan] * 3,
        "settling_time_s": None if diverged else settling_time(t, en, spec.settle_band),
        "peak_after_onset": peaks_after_onsets(t, en, spec.onsets),
        "max_tilt_rad": float(np.max(tilt)) if tilt.size else math.nan,
        "saturation_fraction": float(np.mean(sat)) if sat.size else 0.0,
        "diverged": diverged,
        "stop_reason": stopped,
        "full_window": full_window,
        "disturbance_estimate_rms": est,
        "estimate_error_rms": est_err,
        "horizontal_error_p95_m": float(np.percentile(np.hypot(ew[:, 0], ew[:, 1]), 95.0)) if ew.size else math.nan,
        "window_s": [t0, t1],
        "sim_time_s": sim_t,
        "ticks": int(t.size),
        "wall_time_s": wall_time,
        "realtime_factor": sim_t / wall_time if wall_time and wall_time > 0 else math.nan,
    }


def json_safe(x: Any) -> Any:
    """NaN/inf → None, tuples → lists (strict JSON)."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    return x


__all__ = ["TRUTH_COLUMNS", "compute_metrics", "json_safe", "peaks_after_onsets", "position_error",
           "settling_time"]
