"""`coax-sitl sweep NAME --grid inertia=0.5:2.0:7,mass=0.8:1.2:5 [--controllers ftdo,eso,pid]`:
a robustness map. Each cell of a grid of plant mismatch and disturbance amplitude is flown by
each controller on the batched core (`sitl_tools.sweep_batched`: one batch per controller and
worker), `--runs` seeded variations per cell; the map is each cell's success rate, median ‖RMS‖
and how many runs diverged.

Grid syntax: comma-separated axes `KEY=LO:HI:N` (N values from LO to HI, linear; `KEY=V` is one
value), at most two axes:
- `inertia`: J_true / J on every axis (replaces the scenario's `mismatch.inertia_scale`; the
  paper's case b is 1.5);
- `mass`: m_true / m (replaces `mismatch.mass_scale`);
- `amplitude`: × every disturbance's amplitude (paper profiles, steps, ramps, sines), wind
  velocity and gust σ (0 = no disturbance).
A gridded quantity is not varied again by the seeds (its `SweepSpec` error is 0 in the cells);
the others vary as in `coax-sitl sweep` (onsets, the other amplitudes, the gust streams).

A run diverged when its error ran away: the monitor's bound (measured ‖ξ − ξd‖ > `divergence_m`
or tilt > `tilt_limit`) or a non-finite state; a run that hit the ground flies on with the
simulator's ground contact (docs/batch.md#ground-contact), and one the simulator judged a crash
(impact or tip-over) is counted apart as `crashed`; the others are scored by the sweep's success rule
(‖RMS‖ ≤ `success_rms_m`). A cell is `ok` (every run succeeded), `diverged` (every run diverged),
`failed` (none succeeded) or `partial`.
Writes the map as JSON (`--out`) and a PNG (`--figure`, matplotlib's Agg backend).
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, replace
from itertools import product
from typing import Any

import numpy as np

from sitl_tools.metrics import json_safe
from sitl_tools.scenario import Scenario, find_scenario, load_scenario, load_scenario_file
from sitl_tools.sweep import SweepSpec, variation, variation_result
from vehicle_sim.disturbances import PaperProfile, parse_disturbances
from vehicle_sim.schema import ConfigError

#: key → (low, high) allowed values, the SweepSpec errors a gridded key turns off
KEYS: dict[str, tuple[float, float, tuple[str, ...]]] = {
    "inertia": (0.1, 10.0, ("inertia_error",)),
    "mass": (0.2, 5.0, ("mass_error",)),
    "amplitude": (0.0, 100.0, ("amplitude_error", "wind_error")),
}
DEFAULT_RUNS = 4


@dataclass(frozen=True)
class Axis:
    key: str
    values: tuple[float, ...]


def parse_grid(text: str) -> list[Axis]:
    """`inertia=0.5:2.0:7,mass=0.8:1.2:5` → axes; ValueError (one line) on anything else."""
    axes: list[Axis] = []
    for part in (p.strip() for p in text.split(",") if p.strip()):
        key, eq, rng = part.partition("=")
        key = key.strip()
        if not eq or key not in KEYS:
            raise ValueError(f"--grid: {part!r}: expected KEY=LO:HI:N with KEY one of {', '.join(KEYS)}")
        if any(a.key == key for a in axes):
            raise ValueError(f"--grid: {key} given twice")
        f = rng.split(":")
        try:
            if len(f) == 1:
                vals = (float(f[0]),)
            elif len(f) == 3:
                n = int(f[2])
                if not 1 <= n <= 50:
                    raise ValueError
                vals = tuple(float(v) for v in np.linspace(float(f[0]), float(f[1]), n))
            else:
                raise ValueError
        except ValueError:
            raise ValueError(f"--grid: {part!r}: expected {key}=LO:HI:N (N in 1..50) or {key}=V") from None
        lo, hi, _ = KEYS[key]
        if not all(math.isfinite(v) and lo <= v <= hi for v in vals):
            raise ValueError(f"--grid: {key} values must be in [{lo:g}, {hi:g}], got {rng}")
        axes.append(Axis(key, vals))
    if not 1 <= len(axes) <= 2:
        raise ValueError("--grid: one or two axes (e.g. inertia=0.5:2.0:7,mass=0.8:1.2:5)")
    return axes


def cell_data(scn: Scenario, cell: dict[str, float]) -> dict[str, Any]:
    """The scenario mapping of one cell (its mismatch and disturbance amplitudes set)."""
    d = copy.deepcopy(scn.data)
    mm = dict(d.get("mismatch") or {})
    if "inertia" in cell:
        mm["inertia_scale"] = [cell["inertia"]] * 3
    if "mass" in cell:
        mm["mass_scale"] = cell["mass"]
    d["mismatch"] = mm
    f = cell.get("amplitude")
    if f is not None and d.get("disturbances"):
        els = parse_disturbances(scn.sim_config.disturbances_node, scn.sim_config.plant.body.mass,
                                 scn.seed, scn.sim_config.dt).elements
        out = []
        for item, el in zip(d["disturbances"], els, strict=True):
            item = dict(item)
            typ = item.get("type")
            if isinstance(el, PaperProfile):
                item["amplitude"] = [a * f for a in el.amplitude]
            elif typ in ("wind", "gust"):
                key = "velocity" if typ == "wind" else "sigma"
                v = item[key]
                item[key] = [x * f for x in (v if isinstance(v, (list, tuple)) else [float(v)] * 3)]
            elif typ is not None:
                key = "amplitude" if typ.endswith("_sine") else "value"
                item[key] = [float(x) * f for x in item[key]]
            out.append(item)
        d["disturbances"] = out
    return d


def cells(axes: list[Axis]) -> list[dict[str, float]]:
    return [dict(zip([a.key for a in axes], vals, strict=True)) for vals in product(*(a.values for a in axes))]


def fly_cells(source: tuple[dict[str, Any], str, str | None], controller: str, axes: list[Axis],
              spec: SweepSpec, worlds: list[tuple[int, int]]) -> list[dict[str, Any]]:
    """(cell index, seed) worlds of one controller flown as batches; one small row each (what a
    worker returns)."""
    from sitl_tools.sweep_batched import DEFAULT_BATCH, fly

    scn = load_scenario(*source)
    if scn.controller.name != controller:
        scn = scn.with_controller(controller)
    cs = cells(axes)
    cell_spec = replace(spec, **{e: 0.0 for a in axes for e in KEYS[a.key][2]})
    by_cell = {i: load_scenario(cell_data(scn, cs[i]), scn.file, scn.base_dir) for i in {c for c, _ in worlds}}
    out: list[dict[str, Any]] = []
    for c0 in range(0, len(worlds), DEFAULT_BATCH):
        chunk = worlds[c0:c0 + DEFAULT_BATCH]
        vs = [variation(by_cell[c], cell_spec, s) for c, s in chunk]
        ws = [load_scenario({**d, "vehicle": scn.vehicle}, scn.file, scn.base_dir) for d, _ in vs]
        fl = fly(ws)
        for k, ((c, s), (_d, params)) in enumerate(zip(chunk, vs, strict=True)):
            r = variation_result(params, fl.metrics(k), spec)
            out.append({"cell": c, "seed": s, "success": r["success"], "rms_norm_m": r["rms_norm_m"],
                        "max_error_m": r["max_error_m"], "diverged": r["diverged"],
                        "crashed": bool(r["crashed"]), "stop_reason": r["stop_reason"]})
    return out


def _cell_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(rows)
    ok = sum(r["success"] for r in rows)
    div = sum(r["diverged"] for r in rows)
    crashed = sum(r["crashed"] for r in rows)
    fin = [r["rms_norm_m"] for r in rows if not r["diverged"]
           and r["rms_norm_m"] is not None and math.isfinite(r["rms_norm_m"])]
    status = "ok" if ok == n else "diverged" if div == n else "failed" if ok == 0 else "partial"
    return {"runs": n, "successes": ok, "success_rate": ok / n if n else 0.0, "diverged": div,
            "crashed": crashed, "rms_norm_p50_m": float(np.median(fin)) if fin else None,
            "rms_norm_max_m": max(fin) if fin else None, "status": status}


def grid(scn: Scenario, axes: list[Axis], controllers: list[str], runs: int = DEFAULT_RUNS,
         workers: int = 2, seed_base: int | None = None) -> dict[str, Any]:
    """The map: {axes, controllers, cells: [{controller, <keys>, success_rate, ...}], wall_time_s}."""
    from sitl_tools.sweep_batched import check_batchable, split

    spec = SweepSpec.from_node(scn.sweep)
    base = scn.seed if seed_base is None else seed_base
    cs = cells(axes)
    worlds = [(c, base + i) for c in range(len(cs)) for i in range(runs)]
    for name in controllers:
        check_batchable(scn if name == scn.controller.name else scn.with_controller(name))
    src = (scn.data, scn.file, scn.base_dir)
    # a controller's worlds split over the workers only in parts of ≥ 64 worlds: a numpy tick
    # costs about the same for 20 worlds as for 500 (docs/batch.md#figures)
    per = max(1, min(workers, len(worlds) // 64))
    tasks = [(name, part) for name in controllers for part in split(worlds, per)]
    t0 = time.perf_counter()
    if workers <= 1:
        got = [fly_cells(src, name, axes, spec, part) for name, part in tasks]
    else:
        with ProcessPoolExecutor(max_workers=workers) as ex:
            got = list(ex.map(fly_cells, [src] * len(tasks), [n for n, _ in tasks], [axes] * len(tasks),
                              [spec] * len(tasks), [p for _, p in tasks]))
    out_cells = []
    for name in controllers:
        rows = [r for (n, _), part in zip(tasks, got, strict=True) if n == name for r in part]
        for i, cell in enumerate(cs):
            out_cells.append({"controller": name, **cell, **_cell_summary([r for r in rows if r["cell"] == i])})
    return {"scenario": scn.name, "axes": [asdict(a) for a in axes], "controllers": controllers,
            "runs_per_cell": runs, "seeds": [base + i for i in range(runs)], "spec": asdict(spec),
            "cells": out_cells, "wall_time_s": time.perf_counter() - t0}


# ------------------------------------------------------------------------------------------------
def _label(c: dict[str, Any]) -> str:
    if c["status"] == "diverged":
        return "diverged"
    rms = c["rms_norm_p50_m"]
    txt = f"{100 * c['success_rate']:.0f}%" + ("" if rms is None else f" {100 * rms:.1f}")
    if c["diverged"]:
        txt += f" ({c['diverged']} div)"
    return txt


def format_map(r: dict[str, Any]) -> str:
    """One table per controller: rows the first axis, columns the second; each cell 'success %
    median ‖RMS‖ [cm]', or 'diverged' when every run did."""
    axes = r["axes"]
    k0 = axes[0]["key"]
    k1 = axes[1]["key"] if len(axes) > 1 else None
    cols = axes[1]["values"] if k1 else [None]
    lines = [f"{r['scenario']}: robustness map, {r['runs_per_cell']} runs per cell, success ‖RMS‖ ≤ "
             f"{100 * r['spec']['success_rms_m']:.1f} cm; cell = success %, median ‖RMS‖ [cm] "
             f"({r['wall_time_s']:.1f} s wall)"]
    for name in r["controllers"]:
        lines.append(f"  {name}: {k0} ↓" + (f", {k1} →" if k1 else ""))
        lines.append("    " + f"{'':>8}" + "".join(f"{'' if v is None else f'{v:g}':>18}" for v in cols))
        for v0 in axes[0]["values"]:
            row = []
            for v1 in cols:
                c = next(c for c in r["cells"] if c["controller"] == name and c[k0] == v0
                         and (k1 is None or c[k1] == v1))
                row.append(f"{_label(c):>18}")
            lines.append("    " + f"{v0:>8g}" + "".join(row))
    return "\n".join(lines)


def plot_map(r: dict[str, Any], path: str) -> str:
    """The success rate per cell as a colour map per controller, each cell labelled (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = r["axes"]
    k0 = axes[0]["key"]
    k1 = axes[1]["key"] if len(axes) > 1 else None
    v0s = axes[0]["values"]
    v1s = axes[1]["values"] if k1 else [None]
    n = len(r["controllers"])
    fig, axs = plt.subplots(1, n, figsize=(max(6.0, 1.2 + (0.9 * len(v1s) + 1.2) * n), 1.6 + 0.55 * len(v0s)),
                            squeeze=False)
    for ax, name in zip(axs[0], r["controllers"], strict=True):
        img = np.zeros((len(v0s), len(v1s)))
        for i, v0 in enumerate(v0s):
            for j, v1 in enumerate(v1s):
                c = next(c for c in r["cells"] if c["controller"] == name and c[k0] == v0
                         and (k1 is None or c[k1] == v1))
                img[i, j] = c["success_rate"]
                ax.text(j, i, _label(c).replace(" (", "\n("), ha="center", va="center", fontsize=7)
        ax.imshow(img, cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto", origin="lower", alpha=0.6)
        ax.set_title(name)
        ax.set_yticks(range(len(v0s)), [f"{v:g}" for v in v0s])
        ax.set_ylabel(k0)
        ax.set_xticks(range(len(v1s)), ["" if v is None else f"{v:g}" for v in v1s])
        if k1:
            ax.set_xlabel(k1)
    fig.suptitle(f"{r['scenario']}: success rate (‖RMS‖ ≤ {100 * r['spec']['success_rms_m']:.1f} cm) and\n"
                 f"median ‖RMS‖ [cm] per cell, {r['runs_per_cell']} runs per cell", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def cmd_grid(args: argparse.Namespace) -> int:
    """`coax-sitl sweep NAME --grid ...` (the sweep's arguments)."""
    try:
        axes = parse_grid(args.grid)
        runs = DEFAULT_RUNS if args.runs is None else args.runs
        if runs < 1 or args.workers < 1:
            raise ValueError("--runs and --workers must be ≥ 1")
        if args.engine != "local":
            raise ValueError("--grid runs on local worker processes (--engine local)")
        scn = load_scenario_file(find_scenario(args.file))
        names = [c.strip() for c in (args.controllers or scn.controller.name).split(",") if c.strip()]
        r = grid(scn, axes, names, runs, args.workers, args.seed_base)
    except (ConfigError, ValueError, RuntimeError, OSError) as e:
        print(f"coax-sitl sweep: error: {e}", file=sys.stderr)
        return 2
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            json.dump(json_safe(r), fh, indent=1)
    if args.figure:
        plot_map(r, args.figure)
    if args.json:
        print(json.dumps(json_safe(r)))
    else:
        print(format_map(r))
    return 0


__all__ = ["Axis", "cell_data", "cells", "cmd_grid", "format_map", "grid", "parse_grid", "plot_map"]
