"""`coax-sitl run FILE [--processes] [--json] [--out DIR]`: fly one scenario headless and score it.

Both transports are the real autopilot path (`sitl_tools.scenario_pilot`):
- one process (default): `sitl_tools.inprocess.run_inprocess`, the same encoded simulator-link
  messages through memory; the plant's truth (true state, injected F̄ext, Γ̄ext) is read from the
  simulator at each tick;
- `--processes`: `coax-sim` and the scenario pilot as two processes over UDP lockstep; the truth
  is recovered afterwards by replaying the plant on the logged actuator channels (through the
  same float32 link encoding), which reproduces the served flight bit for bit.

The table (autopilot log columns + `metrics.TRUTH_COLUMNS`) is scored by `metrics.compute_metrics`
in both cases, so the two transports give the same metrics (wall time aside).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import pickle
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import yaml

from autopilot.loop import ROW_COLUMNS
from simlink.actuation import ActuatorDecoder, ActuatorEncoder
from simlink.home import DEFAULT_HOME
from sitl_tools.children import child_command
from sitl_tools.metrics import TRUTH_COLUMNS, compute_metrics, json_safe
from sitl_tools.scenario import Scenario, find_scenario, load_scenario_file
from vehicle_sim.schema import ConfigError
from vehicle_sim.simulator import Simulator

log = logging.getLogger(__name__)

COLUMNS: tuple[str, ...] = (*ROW_COLUMNS, *TRUTH_COLUMNS)
#: controllers whose ϑ1/ϑ2 are disturbance estimates (none: ϑ = 0; pid: integrators, not ϑ)
ESTIMATING = ("ftdo", "eso", "adaptive")


@dataclass
class RunResult:
    scenario: str
    controller: str
    metrics: dict[str, Any]
    columns: tuple[str, ...] = COLUMNS
    rows: list[tuple] = field(default_factory=list)
    csv_path: str | None = None
    figures: list[str] = field(default_factory=list)

    def table(self, names: tuple[str, ...] | None = None, every: int = 1) -> dict[str, list]:
        """Column name → values (optionally a subset and every n-th row)."""
        idx = {c: i for i, c in enumerate(self.columns)}
        want = names or self.columns
        rows = self.rows[::every]
        return {c: [r[idx[c]] for r in rows] for c in want}


def _trim(rows: list[tuple], duration: float) -> list[tuple]:
    """Ticks at t < duration (the UDP app also answers the exchange at t = duration)."""
    end = duration - 1e-9
    return [r for r in rows if r[0] < end]


def stop_reason(rows: list[tuple], scn: Scenario) -> str:
    """Why the run ended before `duration` (the pilot's measured divergence), '' if it did not."""
    period = 1.0 / scn.controller.rate_hz
    if not rows:
        return "no control ticks"
    last = rows[-1]
    if last[0] >= scn.duration - 1.5 * period:
        return ""
    return f"diverged at t={last[0]:.3f} s (pilot stopped the flight)"


def crash_fields(sim: Simulator) -> dict[str, Any]:
    """`crashed`, `crash_time_s`, `crash_reason`: what the simulator judged at the ground
    (an impact or a tip-over, docs/model.md#ground-contact-ours); the autopilot never knows."""
    t = sim.crash_t
    return {"crashed": t is not None, "crash_time_s": t, "crash_reason": sim.crash or None}


def _score(scn: Scenario, rows: list[tuple], wall: float) -> dict[str, Any]:
    cols = dict(zip(COLUMNS, zip(*rows, strict=True), strict=True)) if rows else {c: () for c in COLUMNS}
    m = compute_metrics(cols, scn.metrics, has_estimates=scn.controller.name in ESTIMATING,
                        stopped=stop_reason(rows, scn), wall_time=wall)
    m["scenario"] = scn.name
    m["controller"] = scn.controller.name
    m["estimator"] = scn.estimator.type
    m["duration_s"] = scn.duration
    return m


# ------------------------------------------------------------------------------------------------
def run_one_process(scn: Scenario, info: dict[str, Any] | None = None) -> tuple[list[tuple], float]:
    """Rows (log columns + truth) of one in-process flight, and its wall time; `info` gets the
    plant's `crash_fields`."""
    from sitl_tools.inprocess import run_inprocess
    from sitl_tools.scenario_pilot import build_scenario_autopilot

    sim = Simulator(scn.sim_config)
    parts, _mon = build_scenario_autopilot(scn)
    rows: list[tuple] = []
    append = rows.append
    truth = sim.truth_row  # TRUTH_COLUMNS

    def on_row(row: tuple) -> None:
        append(row + truth())

    res = run_inprocess(scn.duration, sim=sim, parts=parts, exchange_hz=scn.exchange_hz,
                        keep_rows=False, on_row=on_row)
    if info is not None:
        info.update(crash_fields(sim))
    return _trim(rows, scn.duration), res.wall_time


def replay_truth(scn: Scenario, rows: list[tuple], info: dict[str, Any] | None = None) -> list[tuple]:
    """The plant's truth at each logged tick, by replaying the simulator on the logged channels.

    The channels go through the same HIL_ACTUATOR_CONTROLS encoding (float32) the served
    simulator decoded, and the noise/gust streams restart from the seed, so the replay is the
    served flight. A tick time that does not match the replayed clock is an error, not a guess.
    `info` gets the replayed plant's `crash_fields` (the served plant's, by the same argument).
    """
    sim = Simulator(scn.sim_config)
    enc, dec = ActuatorEncoder(), ActuatorDecoder()
    steps = int(round(scn.sim_config.physics_rate_hz / scn.exchange_hz))
    iu = ROW_COLUMNS.index("u0")
    ia = ROW_COLUMNS.index("armed")
    out = []
    for r in rows:
        if abs(sim.t - r[0]) > 1e-7:
            raise RuntimeError(f"replay out of step: log tick at t={r[0]!r}, plant at {sim.t!r}")
        out.append(tuple(r[: len(ROW_COLUMNS)]) + sim.truth_row())
        frame, _ = dec.decode(enc.encode(int(round(r[0] * 1e6)), *r[iu:iu + 4], bool(r[ia])))
        u0, u1, u2, u3 = frame.u  # type: ignore[union-attr]
        for _ in range(steps):
            sim.step_normalized(u0, u1, u2, u3, frame.armed)  # type: ignore[union-attr]
    if info is not None:
        info.update(crash_fields(sim))
    return out


def _read_rows(log_dir: str) -> list[tuple]:
    """The pilot process's rows (`scenario_pilot.ROWS_FILE`: written by this package's own pilot
    into a work directory of this run, so unpickling it trusts nothing from outside)."""
    from sitl_tools.scenario_pilot import ROWS_FILE

    path = os.path.join(log_dir, ROWS_FILE)
    try:
        with open(path, "rb") as fh:
            rows = pickle.load(fh)
    except OSError as e:
        raise RuntimeError(f"the scenario pilot wrote no rows ({path}: {e.strerror})") from e
    if not isinstance(rows, list) or any(len(r) != len(ROW_COLUMNS) for r in rows):
        raise RuntimeError(f"{path}: not the pilot's rows of {len(ROW_COLUMNS)} columns")
    return rows


def _free_instance(start: int = 60) -> int:
    from simlink.ports import endpoints
    from sitl_tools.launcher import check_ports

    for n in range(start, start + 30):
        if check_ports(endpoints(n)) is None:
            return n
    raise RuntimeError(f"no free SITL instance in {start}..{start + 29}")


def run_two_processes(scn: Scenario, work_dir: str, timeout: float = 600.0,
                      info: dict[str, Any] | None = None) -> tuple[list[tuple], float]:
    """coax-sim + the scenario pilot over UDP lockstep (unpaced); rows with replayed truth
    (`info`: the replayed plant's `crash_fields`)."""
    os.makedirs(work_dir, exist_ok=True)
    plant_path = os.path.join(work_dir, "plant.yaml")
    with open(plant_path, "w", encoding="utf-8") as fh:
        yaml.safe_dump(scn.plant, fh, sort_keys=False)
    # the scenario as flown (it may be a variation of its file), relative paths against its dir
    scn_path = os.path.join(work_dir, "scenario.yaml")
    with open(scn_path, "w", encoding="utf-8") as fh:
        yaml.safe_dump(scn.data, fh, sort_keys=False)
    base_dir = scn.base_dir or os.getcwd()
    log_dir = os.path.join(work_dir, "autopilot_logs")
    inst = _free_instance()
    w0 = time.perf_counter()
    # both children run the build this process runs, whatever the cwd (sitl_tools.children)
    sim = subprocess.Popen(child_command(
        "vehicle_sim.server", "--instance", str(inst), "--speed", "0",
        "--scenario", plant_path, "--rate", repr(scn.exchange_hz),
        "--duration", repr(scn.duration), "--log-level", "WARNING",
        # the full-precision home the scenario pilot's estimator uses (the
        # server's default is rounded to 6 digits: 4.7 m north of it)
        "--home", ",".join(repr(v) for v in DEFAULT_HOME)))
    try:
        pilot = subprocess.run(child_command(
            "sitl_tools.scenario_pilot", "--scenario", scn_path,
            "--base-dir", base_dir, "--instance", str(inst), "--log-dir", log_dir),
            timeout=timeout, check=False)
        wall = time.perf_counter() - w0
    finally:
        if sim.poll() is None:
            sim.terminate()
        try:
            sim.wait(5.0)
        except subprocess.TimeoutExpired:
            sim.kill()
            sim.wait()
    if pilot.returncode != 0:
        raise RuntimeError(f"the scenario pilot exited with code {pilot.returncode}")
    wall = _flight_wall_time(log_dir, wall)
    rows = _trim(_read_rows(log_dir), scn.duration)
    return replay_truth(scn, rows, info), wall


def _flight_wall_time(log_dir: str, fallback: float) -> float:
    """The pilot process's own wall time of the flight (first exchange to last), as the one-process
    run measures its loop: without the two interpreters' start-up (about a second, most of the
    gap between `--processes` and bench/sitl_rtf.py's (b) on a 60 s flight)."""
    from sitl_tools.scenario_pilot import FLIGHT_TIME_FILE

    try:
        with open(os.path.join(log_dir, FLIGHT_TIME_FILE), encoding="utf-8") as fh:
            return float(json.load(fh)["wall_s"])
    except (OSError, ValueError, KeyError):
        log.warning("no flight time from the pilot process: wall time includes its start-up")
        return fallback


# ------------------------------------------------------------------------------------------------
def write_table(path: str, rows: list[tuple], columns: tuple[str, ...] = COLUMNS) -> str:
    """CSV in the flight-log format (header, floats in repr form) with the truth columns appended."""
    imode = columns.index("mode") if "mode" in columns else -1
    fmt = ",".join("%s" if i == imode else "%r" for i in range(len(columns))) + "\n"
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(",".join(columns) + "\n")
        fh.writelines(fmt % r for r in rows)
    return path


def run_scenario(scn: Scenario, processes: bool = False, out_dir: str | None = None,
                 plots: bool = True, keep_rows: bool = True) -> RunResult:
    """Fly and score a scenario; with `out_dir`, write the table CSV, metrics.json and figures."""
    info: dict[str, Any] = {}
    if processes:
        tmp = out_dir or tempfile.mkdtemp(prefix="coax-run-")
        try:
            rows, wall = run_two_processes(scn, os.path.join(tmp, "processes"), info=info)
        finally:
            if out_dir is None:
                shutil.rmtree(tmp, ignore_errors=True)
    else:
        rows, wall = run_one_process(scn, info)
    metrics = _score(scn, rows, wall)
    metrics.update(info)
    res = RunResult(scn.name, scn.controller.name, metrics, rows=rows if keep_rows or out_dir else [])
    if out_dir is not None:
        os.makedirs(out_dir, exist_ok=True)
        base = f"{scn.name}_{scn.controller.name}"
        res.csv_path = write_table(os.path.join(out_dir, base + ".csv"), rows)
        with open(os.path.join(out_dir, base + ".metrics.json"), "w", encoding="utf-8") as fh:
            json.dump(json_safe(res.metrics), fh, indent=2)
        if plots:
            from gcs_tools.plots import plot_table

            res.figures = plot_table(res.table(), out_dir, base, title=f"{scn.name} · {scn.controller.name}")
    if not keep_rows:
        res.rows = []
    return res


# ------------------------------------------------------------------------------------------------
def format_metrics(m: dict[str, Any]) -> str:
    """A few human-readable lines."""
    def f(v: Any, unit: str = "", nd: int = 4) -> str:
        return "n/a" if v is None else f"{v:.{nd}g}{unit}"

    rms = m["rms_error_m"]
    est = m.get("disturbance_estimate_rms")
    lines = [
        f"{m['scenario']} · {m['controller']}: {'DIVERGED (' + m['stop_reason'] + ')' if m['diverged'] else 'ok'}"
        + (f", CRASHED at t={m['crash_time_s']:.3f} s ({m['crash_reason']})" if m.get("crashed") else ""),
        f"  RMS error [x y z] over {m['window_s'][0]:g}–{m['window_s'][1]:g} s: "
        + " ".join(f(v, " m") for v in rms),
        f"  max error {f(m['max_error_m'], ' m')}, settling {f(m['settling_time_s'], ' s')}, "
        f"max tilt {f(m['max_tilt_rad'], ' rad')}, saturated {100 * m['saturation_fraction']:.1f} % of ticks",
    ]
    if est:
        lines.append("  ϑ1 − F̄ext RMS " + " ".join(f(v) for v in est["force_mps2"]) + " m/s², "
                     "ϑ2 − Γ̄ext RMS " + " ".join(f(v) for v in est["moment_radps2"]) + " rad/s²")
    ee = m.get("estimate_error_rms")
    if ee and m.get("estimator", "truth") != "truth":
        lines.append(f"  {m['estimator']} estimate error RMS: position " + " ".join(f(v) for v in ee["position_m"])
                     + " m, velocity " + " ".join(f(v) for v in ee["velocity_mps"])
                     + " m/s, attitude " + " ".join(f(v) for v in ee["attitude_rad"]) + " rad")
    lines.append(f"  {m['sim_time_s']:.1f} simulated s in {m['wall_time_s']:.2f} wall s "
                 f"({m['realtime_factor']:.1f}× real time)")
    return "\n".join(lines)


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="scenario YAML, or the name of a shipped one (e.g. paper_b)")
    p.add_argument("--processes", action="store_true",
                   help="run coax-sim and the autopilot as two processes over UDP lockstep")
    p.add_argument("--json", action="store_true", help="print one JSON object with the metrics")
    p.add_argument("--out", default=None, help="write the per-tick CSV, metrics.json and figures here")
    p.add_argument("--controller", default=None, help="fly this controller instead of the file's")
    p.add_argument("--no-plots", action="store_true", help="with --out: no figures")


def cmd_run(args: argparse.Namespace, echo: Callable[[str], None] = print) -> int:
    try:
        scn = load_scenario_file(find_scenario(args.file))
        if args.controller:
            scn = scn.with_controller(args.controller)
    except ConfigError as e:
        print(f"coax-sitl run: error: {e}", file=sys.stderr)
        return 2
    try:
        res = run_scenario(scn, processes=args.processes, out_dir=args.out,
                           plots=not args.no_plots, keep_rows=False)
    except (RuntimeError, OSError) as e:
        print(f"coax-sitl run: error: {e}", file=sys.stderr)
        return 1
    if args.json:
        echo(json.dumps(json_safe(res.metrics)))
    else:
        echo(format_metrics(res.metrics))
        if res.csv_path:
            echo(f"  wrote {res.csv_path} and {len(res.figures)} figures")
    return 0


__all__ = ["COLUMNS", "RunResult", "add_run_arguments", "cmd_run", "replay_truth", "run_scenario",
           "write_table"]
