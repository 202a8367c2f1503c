"""`coax-sitl reproduce [--out DIR] [--quick] [--workers K]`: the paper's experiments and the
controller comparison, as a results table (DIR/report.md, DIR/results.json) and PNG figures that
mirror the paper's Figs. 3–11.

Why a fixed job list: the report is a benchmark that must mean the same thing on every machine:
each shipped scenario (`sitl_tools/data/scenarios`) flown by each controller, through the real
one-process autopilot path (`sitl_tools.runner`), in a process pool (2 workers by default: the
machine this was measured on has 2 cores).

Figures (paper → file): Fig. 3 case a position → fig03_case_a_position.png; Figs. 4–6 case b
position, φd/θd, Ω/δ → fig04…fig06; Figs. 7–9 the same for case c → fig07…fig09; Fig. 10 case d
without observer / with FTDO / with FTDO and noise → fig10_case_d.png; Fig. 11 FTDO against the
adaptive backstepping → fig11_case_e.png; plus the FTDO estimates against the injected
disturbance (fig_estimates_case_b.png) and the RMS comparison (fig_comparison_rms.png); without
`--quick`, the robustness map of case b's plant (`sitl_tools.robustness`, batched core):
fig_robustness_map.png, robustness.json and a section of the report.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any

from sitl_tools.metrics import json_safe

CONTROLLERS = ("ftdo", "eso", "adaptive", "pid", "none")
#: (scenario, paper case label) flown by every controller
MATRIX = (("paper_b", "a/b/e"), ("paper_c", "c"), ("paper_d", "d"), ("paper_physical", "stress"),
          ("wind_gust", "wind"), ("helix_limits", "helix"), ("paper_b_ekf", "b on the EKF"),
          ("paper_b_ev", "b on the EKF + vision"))
#: the estimator section's rows: case b on the full state, on the EKF with RTK GPS, on the EKF
#: with external vision (motion capture) instead of GPS
ESTIMATOR_RUNS = (("paper_b", "full state (truth)"), ("paper_b_ekf", "EKF, RTK GPS"),
                  ("paper_b_ev", "EKF, external vision"))
#: (scenario, controller) flown once more: Fig. 10c
EXTRA = (("paper_d_noise", "ftdo"),)
QUICK = (("paper_b", "ftdo"), ("paper_b", "none"))
#: the robustness map of the full report (`sitl_tools.robustness`, on the batched core): case b's
#: plant over inertia mismatch × disturbance amplitude, every controller, 2 seeds per cell
MAP_SCENARIO = "paper_b"
MAP_GRID = "inertia=0.5:2.5:5,amplitude=0:3:4"
MAP_RUNS = 2
#: (scenario, controller) whose tables the figures need
FIGURE_RUNS = {("paper_b", "none"), ("paper_b", "ftdo"), ("paper_b", "adaptive"), ("paper_c", "ftdo"),
               ("paper_d", "none"), ("paper_d", "ftdo"), ("paper_d_noise", "ftdo")}
PLOT_COLUMNS = (
    "t", *(f"ref_pos_{a}" for a in "xyz"), *(f"true_pos_{a}" for a in "xyz"), "roll", "pitch",
    "roll_d", "pitch_d", "omega1_cmd", "omega2_cmd", "delta_cx_cmd", "delta_cy_cmd",
    *(f"theta1_{a}" for a in "xyz"), *(f"theta2_{a}" for a in "xyz"),
    *(f"fbar_{a}" for a in "xyz"), *(f"gbar_{a}" for a in "xyz"),
)
PLOT_EVERY = 5  # 100 Hz of the 500 Hz ticks is plenty for a figure


@dataclass
class Job:
    scenario: str
    controller: str
    want_table: bool


def jobs(quick: bool = False) -> list[Job]:
    pairs = list(QUICK) if quick else [(s, c) for s, _ in MATRIX for c in CONTROLLERS] + list(EXTRA)
    return [Job(s, c, (s, c) in FIGURE_RUNS) for s, c in pairs]


def run_job(job: Job) -> tuple[Job, dict[str, Any], dict[str, list] | None]:
    """One flight in a worker process: its metrics and, for figure runs, a thinned table."""
    from sitl_tools.runner import run_scenario
    from sitl_tools.scenario import find_scenario, load_scenario_file

    scn = load_scenario_file(find_scenario(job.scenario))
    if scn.controller.name != job.controller:
        scn = scn.with_controller(job.controller)
    res = run_scenario(scn, keep_rows=job.want_table)
    tab = res.table(PLOT_COLUMNS, PLOT_EVERY) if job.want_table else None
    return job, res.metrics, tab


class Progress:
    """A one-line progress bar on stderr (plain lines when stderr is not a terminal)."""

    def __init__(self, total: int, stream: Any = sys.stderr) -> None:
        self.total, self.done, self.stream = total, 0, stream
        self.t0 = time.perf_counter()
        self.tty = hasattr(stream, "isatty") and stream.isatty()

    def step(self, label: str) -> None:
        self.done += 1
        n = 30
        k = n * self.done // self.total
        el = time.perf_counter() - self.t0
        line = f"[{'#' * k}{'.' * (n - k)}] {self.done}/{self.total} {el:5.1f} s  {label}"
        if self.tty:
            self.stream.write("\r" + line.ljust(100))
            if self.done == self.total:
                self.stream.write("\n")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


#: a flight on the EKF costs about this many times one on the full state (bench/estimator_tick.py)
EKF_COST = 3.0


def expected_cost(job: Job) -> float:
    """Simulated seconds, weighted by what flying them costs: the pool starts the dearest flights
    first, so the last one to finish is a cheap one and no worker idles long at the end."""
    from sitl_tools.scenario import find_scenario, load_scenario_file

    scn = load_scenario_file(find_scenario(job.scenario))
    return scn.duration * (EKF_COST if scn.estimator.type != "truth" else 1.0)


def run_all(job_list: list[Job], workers: int = 2, progress: Progress | None = None
            ) -> list[tuple[Job, dict[str, Any], dict[str, list] | None]]:
    """Run the jobs in a process pool, dearest first; results in job order."""
    out: dict[int, tuple] = {}
    order = sorted(range(len(job_list)), key=lambda i: -expected_cost(job_list[i]))
    with ProcessPoolExecutor(max_workers=workers) as ex:
        futs = {ex.submit(run_job, job_list[i]): i for i in order}
        for f in as_completed(futs):
            j, m, tab = f.result()
            out[futs[f]] = (j, m, tab)
            if progress is not None:
                progress.step(f"{j.scenario} · {j.controller}: "
                              f"{'diverged' if m['diverged'] else 'ok'}")
    return [out[i] for i in range(len(job_list))]


# ------------------------------------------------------------------------------------------------
def _cm(v: float | None) -> str:
    return "–" if v is None or not math.isfinite(v) else f"{100 * v:.2f}"


def _num(v: float | None, fmt: str = "{:.3g}") -> str:
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else fmt.format(v)


def _norm(v: list[float] | None) -> float | None:
    if not v or any(x is None or not math.isfinite(x) for x in v):
        return None
    return math.sqrt(sum(x * x for x in v))


def results_table(results: list[tuple[Job, dict[str, Any], Any]]) -> str:
    """The markdown results table (one row per scenario × controller)."""
    head = ("| scenario | controller | RMS x / y / z [cm] | max ‖e‖ [cm] | settling [s] | max tilt [rad] "
            "| saturated [%] | ‖ϑ1 − F̄ext‖ RMS [m/s²] | ‖ϑ2 − Γ̄ext‖ RMS [rad/s²] | diverged |")
    lines = [head, "|" + "---|" * 10]
    for j, m, _ in results:
        est = m.get("disturbance_estimate_rms") or {}
        rms = " / ".join(_cm(v) for v in m["rms_error_m"])
        div = f"yes, t = {m['sim_time_s']:.1f} s" if m["diverged"] else "no"
        lines.append(
            f"| {j.scenario} | {j.controller} | {rms} | {_cm(m['max_error_m'])} | "
            f"{_num(m['settling_time_s'], '{:.1f}')} | {_num(m['max_tilt_rad'])} | "
            f"{100 * m['saturation_fraction']:.1f} | {_num(_norm(est.get('force_mps2')))} | "
            f"{_num(_norm(est.get('moment_radps2')))} | {div} |")
    return "\n".join(lines)


READINGS = """\
Readings of the paper's ambiguities ([docs/controller.md](../controller.md#readings-of-the-ambiguities)) used by every scenario here:

| # | item | reading used |
|---|---|---|
| 1–5, 7 | C(η,η̇), Ψ1 sign, Ψ2 with ρ̇3, Ω1² sign, θd denominator, K2/K4 | the corrected forms ([docs/controller.md](../controller.md#corrections-of-the-printed-paper); the printed ones diverge) |
| 6 | Σ sign | the paper's Σ = (1/d) sk(e3) (`sigma_sign: 1` in glmav.yaml) |
| 8 | disturbance units | **normalized**: F̄ext = sin(0.1t) m/s² per axis (F_ext = m F̄ext ≤ 0.41 N), Γ̄ext = [0.3, 0.3, 0.5] sin(0.1t) rad/s²; the physical reading (N, N·m) only in `paper_physical` |
| 9 | onsets | "respectively": x at 10 s, y at 30 s, z at 40 s, moments at 10 s; literal Sine × Step in absolute time (jumps at the onsets) |
| 10 | ΔJ = 0.5 J | plant J_true = 1.5 J, controller nominal J |
| 11 | case c noise | σ 0.1 on position and velocity, σ 0.01 on attitude and body rates, a new sample every 1 kHz physics step |
| 12 | η̇d, η̈d | second-order command filter ωn = 10 rad/s, ζ = 1 |
| 14 | references | cases a–c: set-point ξd = [1, 1, 1], ψd = 0; case d: helix xd = cos t − 1, yd = sin t, zd = 0.5 + 0.05t (ω = 1 rad/s), ψd = 0.3 + 0.5 sin 0.5t |
| — | horizon | 60 s; metrics window 15–60 s (5–60 s for wind_gust) |
| — | actuators | [our assumption](../model.md#actuators-ours): Ω ∈ [50, 340] rad/s, lag 0.05 s; \\|δ\\| ≤ 0.26 rad, lag 0.03 s, 5 rad/s |
| — | case e | the adaptive backstepping of ref. [24] is our implementation (`adaptive`), not the authors' code |
"""


def estimator_table(results: list[tuple[Job, dict[str, Any], Any]]) -> str:
    """Each controller on case b flown on the full state, on the EKF with GPS and on the EKF with
    external vision (`ESTIMATOR_RUNS`, docs/estimation.md): tracking and estimate errors."""
    by = {(j.scenario, j.controller): m for j, m, _ in results}
    lines = ["| controller | state from | scenario | RMS x / y / z [cm] "
             "| estimate error RMS position [cm] | attitude [°] |", "|" + "---|" * 6]
    for c in CONTROLLERS:
        for scenario, source in ESTIMATOR_RUNS:
            m = by.get((scenario, c))
            if m is None:
                continue
            ee = m.get("estimate_error_rms") or {}
            att = ee.get("attitude_rad")
            lines.append(f"| {c} | {source} | `{scenario}` | "
                         f"{' / '.join(_cm(v) for v in m['rms_error_m'])} | "
                         f"{' / '.join(_cm(v) for v in ee.get('position_m') or []) or '–'} | "
                         f"{' / '.join(_num(math.degrees(v), '{:.2f}') for v in att) if att else '–'} |")
    return "\n".join(lines) if len(lines) > 2 else ""


def onset_table(results: list[tuple[Job, dict[str, Any], Any]]) -> str:
    """The peak ‖e‖ after each disturbance onset (one row per scenario × controller)."""
    rows = [(j, m) for j, m, _ in results if m.get("peak_after_onset")]
    if not rows:
        return ""
    onsets = sorted({p["onset_s"] for _, m in rows for p in m["peak_after_onset"]})
    head = "| scenario | controller | " + " | ".join(
        f"peak after {t:g} s [cm] (at [s])" for t in onsets) + " |"
    lines = [head, "|" + "---|" * (2 + len(onsets))]
    for j, m in rows:
        by = {p["onset_s"]: p for p in m["peak_after_onset"]}
        cells = []
        for t in onsets:
            p = by.get(t)
            cells.append("–" if p is None or p["max_error_m"] is None
                         else f"{_cm(p['max_error_m'])} ({p['at_s']:.1f})")
        lines.append(f"| {j.scenario} | {j.controller} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _figures(results: list[tuple[Job, dict[str, Any], Any]], out_dir: str) -> list[str]:
    import matplotlib.pyplot as plt

    from gcs_tools import plots

    tabs = {(j.scenario, j.controller): t for j, _, t in results if t is not None}
    paths: list[str] = []

    def p(name: str) -> str:
        return os.path.join(out_dir, name)

    b = tabs.get(("paper_b", "ftdo"))
    a = tabs.get(("paper_b", "none"))
    c = tabs.get(("paper_c", "ftdo"))
    if a:
        paths.append(plots.fig_position(a, p("fig03_case_a_position.png"), "Fig. 3 · case a: no observer"))
    if b:
        paths.append(plots.fig_position(b, p("fig04_case_b_position.png"), "Fig. 4 · case b: FTDO"))
        paths.append(plots.fig_attitude_d(b, p("fig05_case_b_attitude_d.png"), "Fig. 5 · case b: φd, θd"))
        paths.append(plots.fig_actuators(b, p("fig06_case_b_actuators.png"), "Fig. 6 · case b: Ω1, Ω2, δcx, δcy"))
        paths.append(plots.fig_estimates(b, p("fig_estimates_case_b.png"), "case b: FTDO estimates vs injected"))
    if c:
        paths.append(plots.fig_position(c, p("fig07_case_c_position.png"), "Fig. 7 · case c: FTDO + noise"))
        paths.append(plots.fig_attitude_d(c, p("fig08_case_c_attitude_d.png"), "Fig. 8 · case c: φd, θd"))
        paths.append(plots.fig_actuators(c, p("fig09_case_c_actuators.png"), "Fig. 9 · case c: Ω1, Ω2, δcx, δcy"))
    d_runs = [(k, lab) for k, lab in ((("paper_d", "none"), "(a) no observer"), (("paper_d", "ftdo"), "(b) FTDO"),
                                      (("paper_d_noise", "ftdo"), "(c) FTDO + noise")) if k in tabs]
    if d_runs:
        fig, axs = plt.subplots(2, len(d_runs), figsize=(4.5 * len(d_runs), 7), squeeze=False)
        for i, (k, lab) in enumerate(d_runs):
            t = tabs[k]
            axs[0][i].plot(t["ref_pos_x"], t["ref_pos_y"], "k--", lw=1.0, label="reference")
            axs[0][i].plot(t["true_pos_x"], t["true_pos_y"], lw=1.0, label="flown")
            axs[0][i].set_title(f"Fig. 10{lab}")
            axs[0][i].set_xlabel("x [m]")
            axs[0][i].set_ylabel("y [m]")
            axs[0][i].axis("equal")
            axs[0][i].legend(fontsize=8)
            axs[1][i].plot(t["t"], t["ref_pos_z"], "k--", lw=1.0)
            axs[1][i].plot(t["t"], t["true_pos_z"], lw=1.0)
            axs[1][i].set_xlabel("t [s]")
            axs[1][i].set_ylabel("z [m]")
            for ax in axs[:, i]:
                ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(p("fig10_case_d.png"), dpi=110)
        plt.close(fig)
        paths.append(p("fig10_case_d.png"))
    e_runs = [(k, lab) for k, lab in ((("paper_b", "ftdo"), "FTDO (this paper)"),
                                      (("paper_b", "adaptive"), "adaptive backstepping [24]")) if k in tabs]
    if len(e_runs) == 2:
        fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        for k, lab in e_runs:
            t = tabs[k]
            for i, ax in enumerate("xyz"):
                axs[i].plot(t["t"], [p_ - r for p_, r in zip(t[f"true_pos_{ax}"], t[f"ref_pos_{ax}"], strict=True)],
                            lw=1.0, label=lab)
                axs[i].set_ylabel(f"{ax} − {ax}d [m]")
                axs[i].grid(alpha=0.3)
        axs[0].legend(fontsize=8)
        axs[0].set_title("Fig. 11 · case e: FTDO vs adaptive backstepping (case b plant)")
        axs[-1].set_xlabel("t [s]")
        fig.tight_layout()
        fig.savefig(p("fig11_case_e.png"), dpi=110)
        plt.close(fig)
        paths.append(p("fig11_case_e.png"))
    # RMS comparison per scenario and controller (log scale; diverged runs are left out)
    scen = [s for s, _ in MATRIX]
    have = {(j.scenario, j.controller): m for j, m, _ in results}
    if any((s, c) in have for s in scen for c in CONTROLLERS) and len(have) > 2:
        fig, ax = plt.subplots(figsize=(9, 4.5))
        width = 0.8 / len(CONTROLLERS)
        for k, ctl in enumerate(CONTROLLERS):
            ys = []
            for s in scen:
                m = have.get((s, ctl))
                v = _norm(m["rms_error_m"]) if m and not m["diverged"] else None
                ys.append(v if v else math.nan)
            ax.bar([i + k * width for i in range(len(scen))], ys, width, label=ctl)
        ax.set_xticks([i + 0.4 - width / 2 for i in range(len(scen))], scen)
        ax.set_yscale("log")
        ax.set_ylabel("‖RMS error‖ over the window [m]")
        ax.set_title("controller comparison (missing bar = diverged)")
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(p("fig_comparison_rms.png"), dpi=110)
        plt.close(fig)
        paths.append(p("fig_comparison_rms.png"))
    return paths


def robustness_section(rmap: dict[str, Any] | None) -> list[str]:
    """The report's robustness map: where each controller's envelope ends (none with --quick)."""
    if rmap is None:
        return []
    from sitl_tools.robustness import format_map

    return [
        "## Robustness map",
        "",
        f"`coax-sitl sweep {rmap['scenario']} --grid {MAP_GRID} --runs {MAP_RUNS} --controllers "
        f"{','.join(rmap['controllers'])}` on the batched core ([docs/batch.md](../batch.md#robustness-map)): "
        "case b's plant with J_true = inertia · J (case b: 1.5) and every disturbance × amplitude "
        "(case b: 1), the other variations of the sweep seeded per run; each cell is the success "
        "rate (‖RMS‖ ≤ 5 cm over 15–60 s) and the median ‖RMS‖ in cm of the runs that did not "
        "diverge, or 'diverged' when every run's error ran away (the 20 m / 1.4 rad bound, or a "
        "non-finite state). Figure: fig_robustness_map.png.",
        "",
        "```",
        format_map(rmap),
        "```",
        "",
    ]


def write_report(results: list[tuple[Job, dict[str, Any], Any]], out_dir: str, wall: float,
                 workers: int, quick: bool, figures: list[str], rmap: dict[str, Any] | None = None) -> str:
    lines = [
        "# Reproduction of Mokhtari, Cherki & Choukchou Braham (2017): results",
        "",
        f"Generated by `coax-sitl reproduce{' --quick' if quick else ''}` "
        f"({len(results)} flights, {workers} worker processes, {wall:.0f} s wall). Each flight is "
        "the real autopilot loop (500 Hz control, ZOH) against the simulator (1 kHz RK4) in one "
        "process, exchanging the encoded simulator-link messages; errors are of the TRUE position "
        "against the reference over the metrics window, the estimate errors of ϑ against the "
        "disturbance the simulator injected.",
        "",
        results_table(results),
        "",
        "Notes: `paper_b` flown by `none` is the paper's case a and by `adaptive` its case e. "
        "ϑ2 estimates the *lumped* rotational disturbance, which includes the ΔJ = 0.5 J mismatch "
        "(≈ Γ̄ext − ⅓ Γ̄a, [docs/controller.md](../controller.md#the-two-ftdos)), so its error against the injected Γ̄ext alone stays large by "
        "construction. `none` and `pid` have no disturbance estimate (–). `paper_physical` reads the "
        "moments in N·m, 6–8× beyond the swashplate's authority: it saturates and diverges with "
        "every controller, as expected ([docs/model.md](../model.md#disturbances)). A diverged flight is stopped by the pilot when "
        "the measured error exceeds 20 m or the tilt 1.4 rad; its window metrics are then '–'.",
        "",
        "Peak error after each disturbance onset: the largest ‖e‖ from an onset to the next one "
        "(or the end), and when it happened. The metrics window above starts after the first "
        "onset (10 s) and so leaves out the transient the onsets cause; this table shows it.",
        "",
        onset_table(results),
        "",
        "## Estimator",
        "",
        "Each controller on case b flown on the full state (`paper_b`, the paper's assumption), "
        "on the onboard EKF with realistic IMU, magnetometer, barometer and RTK GPS "
        "(`paper_b_ekf`), and on the EKF with external vision (motion capture) instead of GPS "
        "(`paper_b_ev`); [docs/estimation.md](../estimation.md). Errors of the TRUE position "
        "over 15–60 s; on the full state the estimate error is the state sample's noise (none).",
        "",
        estimator_table(results),
        "",
        *robustness_section(rmap),
        READINGS,
        "## Figures",
        "",
    ]
    for f in figures:
        name = os.path.basename(f)
        lines.append(f"![{name}]({name})")
    path = os.path.join(out_dir, "report.md")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
    return path


def reproduce(out_dir: str, quick: bool = False, workers: int = 2, progress: bool = True) -> dict[str, Any]:
    """Run, tabulate and plot; returns {report, results, figures, wall_time_s}."""
    os.makedirs(out_dir, exist_ok=True)
    jl = jobs(quick)
    t0 = time.perf_counter()
    results = run_all(jl, workers, Progress(len(jl)) if progress else None)
    figs = _figures(results, out_dir)
    rmap = None
    if not quick:
        from sitl_tools import robustness
        from sitl_tools.scenario import find_scenario, load_scenario_file

        rmap = robustness.grid(load_scenario_file(find_scenario(MAP_SCENARIO)), robustness.parse_grid(MAP_GRID),
                               list(CONTROLLERS), MAP_RUNS, workers)
        figs.append(robustness.plot_map(rmap, os.path.join(out_dir, "fig_robustness_map.png")))
        with open(os.path.join(out_dir, "robustness.json"), "w", encoding="utf-8") as fh:
            json.dump(json_safe(rmap), fh, indent=1)
    wall = time.perf_counter() - t0
    report = write_report(results, out_dir, wall, workers, quick, figs, rmap)
    data = [{"scenario": j.scenario, "controller": j.controller, **json_safe(m)} for j, m, _ in results]
    with open(os.path.join(out_dir, "results.json"), "w", encoding="utf-8") as fh:
        json.dump(data, fh, indent=1)
    return {"report": report, "results": data, "figures": figs, "wall_time_s": wall}


def add_reproduce_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="reproduce", help="output directory (default ./reproduce)")
    p.add_argument("--quick", action="store_true", help="cases a and b only (figures 3–6)")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")


def cmd_reproduce(args: argparse.Namespace) -> int:
    if args.workers < 1:
        print("coax-sitl reproduce: error: --workers must be ≥ 1", file=sys.stderr)
        return 2
    r = reproduce(args.out, args.quick, args.workers)
    print(f"coax-sitl reproduce: wrote {r['report']} and {len(r['figures'])} figures "
          f"in {r['wall_time_s']:.1f} s")
    return 0


__all__ = ["CONTROLLERS", "MATRIX", "add_reproduce_arguments", "cmd_reproduce", "jobs", "reproduce",
           "results_table"]
