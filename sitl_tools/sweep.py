"""`coax-sitl sweep FILE --runs N [--workers K] [--engine local|dask --address HOST:PORT]`:
one scenario over N seeded variations, summarised as a success rate and error percentiles.

Variation i uses seed = base + i (`--seed-base`, default the scenario's seed) for everything:
- plant mass and inertia errors: m_true = m·(1 + U(−e_m, e_m)), J_true,k = J_k·s·(1 + U(−e_J, e_J))
  per axis (on top of the scenario's own mismatch);
- disturbance amplitude ×(1 + U(−e_a, e_a)) per element and axis, onsets ± U(0, jitter) s;
- wind velocity and gust σ ×(1 + U(−e_w, e_w));
- the sensor-noise and gust streams (the scenario's `seed` := the variation's seed).
Ranges come from the scenario's optional `sweep:` section (`SweepSpec` defaults otherwise), so
the same file runs unchanged on local processes or an existing Dask cluster (`dask[distributed]`,
the optional extra `dask`). Each variation is a pure function of (scenario, seed): the same seeds
give the same metrics on any engine.

A run succeeds when it did not diverge and ‖RMS error‖ over the metrics window ≤ `success_rms_m`.
"""

from __future__ import annotations

import copy
import math
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from sitl_tools.metrics import json_safe
from sitl_tools.scenario import Scenario, load_scenario
from vehicle_sim.disturbances import PaperProfile, parse_disturbances
from vehicle_sim.schema import Node

PERCENTILES = (50, 90, 95, 100)


@dataclass(frozen=True)
class SweepSpec:
    mass_error: float = 0.1  # e_m: ± fraction of the mass
    inertia_error: float = 0.3  # e_J: ± fraction per axis
    amplitude_error: float = 0.3  # e_a: ± fraction of each disturbance amplitude
    onset_jitter_s: float = 2.0  # ± seconds on each paper-profile onset and t_start
    wind_error: float = 0.3  # e_w: ± fraction of wind velocity and gust σ
    success_rms_m: float = 0.05  # success: ‖RMS error‖ ≤ this [m] and not diverged

    @classmethod
    def from_node(cls, n: Node) -> SweepSpec:
        d = cls()
        n.reject_unknown(set(asdict(d)))
        return cls(
            n.get_float("mass_error", d.mass_error, lo=0.0, hi=0.8),
            n.get_float("inertia_error", d.inertia_error, lo=0.0, hi=0.9),
            n.get_float("amplitude_error", d.amplitude_error, lo=0.0, hi=10.0),
            n.get_float("onset_jitter_s", d.onset_jitter_s, lo=0.0, hi=1000.0),
            n.get_float("wind_error", d.wind_error, lo=0.0, hi=10.0),
            n.get_float("success_rms_m", d.success_rms_m, lo=0.0, hi=1e3, lo_open=True),
        )


def _u(rng: np.random.Generator, e: float, n: int = 1) -> list[float]:
    return [float(x) for x in rng.uniform(-e, e, n)] if e > 0 else [0.0] * n


def variation(scn: Scenario, spec: SweepSpec, seed: int) -> tuple[dict[str, Any], dict[str, Any]]:
    """The scenario mapping of variation `seed`, and what was varied (for the summary)."""
    rng = np.random.default_rng(seed)
    d = copy.deepcopy(scn.data)
    d["seed"] = seed
    mm = dict(d.get("mismatch") or {})
    base_m = float(mm.get("mass_scale", 1.0))
    ib = mm.get("inertia_scale", 1.0)
    base_j = list(ib) if isinstance(ib, (list, tuple)) else [float(ib)] * 3
    dm = _u(rng, spec.mass_error)[0]
    dj = _u(rng, spec.inertia_error, 3)
    mm["mass_scale"] = base_m * (1.0 + dm)
    mm["inertia_scale"] = [base_j[k] * (1.0 + dj[k]) for k in range(3)]
    d["mismatch"] = mm
    # resolved disturbance elements (vehicle_sim's defaults filled in), in schedule order
    els = parse_disturbances(scn.sim_config.disturbances_node, scn.sim_config.plant.body.mass,
                             scn.seed, scn.sim_config.dt).elements
    raw = d.get("disturbances") or []
    for i, (item, el) in enumerate(zip(raw, els, strict=True)):
        item = dict(item)
        typ = item.get("type")
        if isinstance(el, PaperProfile):
            a = _u(rng, spec.amplitude_error, 3)
            j = _u(rng, spec.onset_jitter_s, 3)
            item["amplitude"] = [el.amplitude[k] * (1.0 + a[k]) for k in range(3)]
            item["onsets"] = [max(0.0, el.onsets[k] + j[k]) for k in range(3)]
        elif typ in ("wind", "gust"):
            w = _u(rng, spec.wind_error, 3)
            key = "velocity" if typ == "wind" else "sigma"
            v = item[key]
            v = list(v) if isinstance(v, (list, tuple)) else [float(v)] * 3
            item[key] = [v[k] * (1.0 + (w[k] if typ == "wind" else abs(w[k]))) for k in range(3)]
        elif typ is not None:
            a = _u(rng, spec.amplitude_error)[0]
            key = "amplitude" if typ.endswith("_sine") else "value"
            item[key] = [float(x) * (1.0 + a) for x in item[key]]
            if "t_start" in item or spec.onset_jitter_s > 0:
                item["t_start"] = max(0.0, float(item.get("t_start", 0.0)) + _u(rng, spec.onset_jitter_s)[0])
        raw[i] = item
    if raw:
        d["disturbances"] = raw
    params = {"seed": seed, "mass_scale": mm["mass_scale"], "inertia_scale": mm["inertia_scale"]}
    return d, params


def run_variation(scn: Scenario, spec: SweepSpec, seed: int) -> dict[str, Any]:
    """Fly variation `seed` (one process); a pure function of its arguments, so any engine may run it."""
    from sitl_tools.runner import run_scenario

    d, params = variation(scn, spec, seed)
    v = load_scenario(d, scn.file, scn.base_dir)
    return variation_result(params, run_scenario(v, keep_rows=False).metrics, spec)


def variation_result(params: dict[str, Any], m: dict[str, Any], spec: SweepSpec) -> dict[str, Any]:
    """A sweep's result row from a run's metrics: success and ‖RMS‖ (the per-process and the
    batched sweep, `sitl_tools.sweep_batched`, both score through here)."""
    rms = m["rms_error_m"]
    norm = math.sqrt(sum(x * x for x in rms)) if all(math.isfinite(x) for x in rms) else math.nan
    ok = (not m["diverged"]) and math.isfinite(norm) and norm <= spec.success_rms_m
    return {**params, "success": ok, "rms_norm_m": norm, **json_safe(m)}


def run_variation_of(source: tuple[dict[str, Any], str, str | None], spec: SweepSpec,
                     seed: int) -> dict[str, Any]:
    """`run_variation` of the scenario loaded from `source` (its raw mapping, file, base
    directory): what is sent to another process. A loaded `Scenario` holds the simulator's
    configuration objects, which the compiled build cannot unpickle (mypyc's frozen classes)."""
    return run_variation(load_scenario(*source), spec, seed)


def _run_local(scn: Scenario, spec: SweepSpec, seeds: list[int], workers: int) -> list[dict]:
    if workers <= 1:
        return [run_variation(scn, spec, s) for s in seeds]
    src = [(scn.data, scn.file, scn.base_dir)] * len(seeds)
    with ProcessPoolExecutor(max_workers=workers) as ex:
        return list(ex.map(run_variation_of, src, [spec] * len(seeds), seeds))


def _run_dask(scn: Scenario, spec: SweepSpec, seeds: list[int], address: str) -> list[dict]:
    try:
        from distributed import Client
    except ImportError:
        raise RuntimeError("the dask engine needs dask[distributed]: pip install 'coaxpilot[dask]'") from None
    with Client(address, timeout="10s") as client:
        src = [(scn.data, scn.file, scn.base_dir)] * len(seeds)
        futs = client.map(run_variation_of, src, [spec] * len(seeds), seeds, pure=False)
        return client.gather(futs)


def summarise(results: list[dict], spec: SweepSpec) -> dict[str, Any]:
    """Success rate and error percentiles over the runs (diverged runs count as failures)."""
    n = len(results)
    ok = [r for r in results if r["success"]]
    fin = [r for r in results if not r["diverged"]]

    def pct(key: str) -> dict[str, float | None]:
        vals = np.array([r[key] for r in fin if r[key] is not None and math.isfinite(r[key])])
        return {f"p{p}": (float(np.percentile(vals, p)) if vals.size else None) for p in PERCENTILES}

    return {
        "runs": n,
        "successes": len(ok),
        "success_rate": len(ok) / n if n else 0.0,
        "diverged": n - len(fin),
        "success_rms_m": spec.success_rms_m,
        "rms_norm_m": pct("rms_norm_m"),
        "max_error_m": pct("max_error_m"),
        "seeds": [r["seed"] for r in results],
    }


def sweep(scn: Scenario, runs: int, workers: int = 2, engine: str = "local",
          address: str | None = None, seed_base: int | None = None) -> dict[str, Any]:
    """Run the sweep; returns {summary, results, spec, wall_time_s}. (On the batched core:
    `sitl_tools.sweep_batched.sweep_batched`, the same result.)"""
    spec = SweepSpec.from_node(scn.sweep)
    seeds = sweep_seeds(scn, runs, seed_base)
    t0 = time.perf_counter()
    if engine == "dask":
        if not address:
            raise ValueError("--engine dask needs --address HOST:PORT of the scheduler")
        results = _run_dask(scn, spec, seeds, address)
    else:
        results = _run_local(scn, spec, seeds, workers)
    return sweep_result(scn, spec, results, t0)


def sweep_seeds(scn: Scenario, runs: int, seed_base: int | None = None) -> list[int]:
    """Variation i's seed: base + i (`--seed-base`, default the scenario's seed)."""
    base = scn.seed if seed_base is None else seed_base
    return [base + i for i in range(runs)]


def sweep_result(scn: Scenario, spec: SweepSpec, results: list[dict], t0: float) -> dict[str, Any]:
    """{scenario, controller, spec, summary, results, wall_time_s} (`t0`: perf_counter at start)."""
    return {"scenario": scn.name, "controller": scn.controller.name, "spec": asdict(spec),
            "summary": summarise(results, spec), "results": results,
            "wall_time_s": time.perf_counter() - t0}


__all__ = ["SweepSpec", "run_variation", "summarise", "sweep", "sweep_result", "sweep_seeds", "variation",
           "variation_result"]
