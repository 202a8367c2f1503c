"""Cost of the autopilot's decision and control work per tick: `Commander.update` and
`controller.update` (ftdo), measured inside the one-process SITL loop.

Flight: that of bench/sitl_rtf.py: 1 kHz physics, 500 Hz control, the paper's
normalized force and moment disturbances with ΔJ = 0.5 J, script "t=0 arm; t=0.2 takeoff 1.5"
(spool-up, climb, hover). Each call is timed with perf_counter_ns; a run reports the median and
the mean µs per call over all ticks. Prints the median over runs.

`--mission` flies instead bench/flight_equality.py's mission flight (a MAVLink-style mission:
take-off, three waypoints, land; the paper's force disturbance), 20 s by default.

`--ref COMMIT` also times the tree of that git commit (exported with `git archive` into a
temporary directory and run in a child process, alternating runs with the working tree), and
prints the ratio of the two measured in the same invocation. `--installed` also times the
installed build (a child run from a scratch directory without PYTHONPATH: the compiled build
after `pip install .`), alternating with the tree as pure Python.

How it times: `Commander.update` through a timing stand-in put in the loop's `commander` slot
(a `CommanderStage`, so the compiled loop takes any object there; a compiled `Commander` takes
no wrapper assigned over its method). The controller's `update` is timed by a wrapper set on
the instance, which only a pure controller accepts: on the compiled build it is not timed.

    python bench/commander_tick.py                        # this tree, 5 runs × 10 s
    python bench/commander_tick.py --ref HEAD~3 --runs 5  # and the ratio to an older commit
    python bench/commander_tick.py --installed --runs 5   # the installed build against the tree
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

from build_compare import installed_build  # noqa: E402  (bench/ is sys.path[0])
from sitl_rtf import SCENARIO, SCRIPT  # noqa: E402  (bench/sitl_rtf.py's flight)


def one_run(seconds: float, mission: bool = False) -> dict[str, float]:
    """Fly once; return median/mean µs per call of the commander and controller updates."""
    from autopilot.app import DEFAULT_HOME, build_autopilot
    from sitl_tools.inprocess import run_inprocess

    with tempfile.TemporaryDirectory() as d:
        scen: str | dict = os.path.join(d, "scenario.yaml")
        Path(scen).write_text(SCENARIO, encoding="utf-8")
        kw: dict = {}
        if mission:  # flight_equality's mission flight: started and armed after the first tick
            from flight_equality import _mission_parts

            parts, c = _mission_parts()
            scen = {"disturbances": [{"type": "paper_force"}]}
            started: list[bool] = []

            def on_row(row: tuple) -> None:
                if not started:
                    started.append(True)
                    assert c.start_mission().accepted and c.arm().accepted

            kw["on_row"] = on_row
        else:
            parts = build_autopilot(None, "ftdo", None, 500.0, SCRIPT, speed=0.0, home=DEFAULT_HOME)
        clock = time.perf_counter_ns
        per: dict[str, list[int]] = {"commander": [], "controller": []}
        parts.core.commander = _TimedCommander(parts.commander, per["commander"], clock)
        f = parts.core.controller.update
        app = per["controller"].append

        def w(*a: object) -> object:
            t0 = clock()
            r = f(*a)
            app(clock() - t0)
            return r

        try:
            parts.core.controller.update = w  # a pure controller only
        except AttributeError:
            pass
        run_inprocess(seconds, scenario=scen, parts=parts, keep_rows=False, **kw)
    res: dict[str, float] = {}
    for k, v in per.items():
        if not v:  # not timed (a compiled controller)
            continue
        res[k + "_median"] = statistics.median(v) / 1000.0
        res[k + "_mean"] = sum(v) / len(v) / 1000.0
        res[k + "_n"] = float(len(v))
    return res


class _TimedCommander:
    """The commander in the loop's slot, its `update` timed; everything else passed through
    (the script runner, which the loop hands this object, calls the command methods)."""

    def __init__(self, c: object, out: list[int], clock: Callable[[], int]) -> None:
        self._c = c
        self._f = c.update  # type: ignore[attr-defined]
        self._app = out.append
        self._clock = clock

    def update(self, *a: object) -> object:
        t0 = self._clock()
        r = self._f(*a)
        self._app(self._clock() - t0)
        return r

    def __getattr__(self, name: str) -> object:
        return getattr(self._c, name)


def child_run(tree: Path | None, seconds: float, mission: bool = False) -> dict[str, float]:
    """One run of `one_run` in a child process importing the packages from `tree` (None: the
    installed build, from a scratch directory)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    with tempfile.TemporaryDirectory() as scratch:
        cwd = tree if tree is not None else scratch
        out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child",
                              str(tree) if tree is not None else "installed",
                              "--seconds", repr(seconds)] + (["--mission"] if mission else []),
                             cwd=cwd, env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def export_tree(commit: str, dest: Path) -> None:
    """`git archive COMMIT | tar -x -C dest` (the working tree and index are not touched)."""
    arch = subprocess.run(["git", "-C", str(ROOT), "archive", commit], check=True,
                          capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=arch, check=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--seconds", type=float, help="simulated seconds per run (10; --mission: 20)")
    ap.add_argument("--mission", action="store_true", help="fly the mission flight, not the hover")
    ap.add_argument("--ref", metavar="COMMIT", help="also time this commit's tree (ratio)")
    ap.add_argument("--installed", action="store_true",
                    help="also time the installed build (the compiled one after `pip install .`)")
    ap.add_argument("--child", metavar="TREE", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.seconds is None:
        a.seconds = 20.0 if a.mission else 10.0
    if a.child:
        import autopilot.commander.commander as cm

        from_tree = Path(cm.__file__).resolve().is_relative_to(ROOT)
        if a.child == "installed" and from_tree:
            raise SystemExit(f"child imported {cm.__file__} from the tree, not the installed build")
        if a.child != "installed" and not Path(cm.__file__).resolve().is_relative_to(Path(a.child).resolve()):
            raise SystemExit(f"child imported {cm.__file__}, not from {a.child}")
        print(json.dumps(one_run(a.seconds, a.mission)))
        return 0
    sys.path.insert(0, str(ROOT))
    keys = ("commander_median", "commander_mean", "controller_median", "controller_mean")
    cur: list[dict[str, float]] = []
    ref: list[dict[str, float]] = []
    inst: list[dict[str, float]] = []
    with tempfile.TemporaryDirectory() as d:
        if a.ref:
            export_tree(a.ref, Path(d))
        for _ in range(a.runs):  # alternated, so machine noise hits both alike
            cur.append(child_run(ROOT, a.seconds, a.mission))
            if a.ref:
                ref.append(child_run(Path(d), a.seconds, a.mission))
            if a.installed:
                inst.append(child_run(None, a.seconds, a.mission))
    n = int(cur[0]["commander_n"])
    print(f"per-tick cost in the one-process SITL loop, {n} ticks × {a.runs} runs "
          + ("(ftdo, flight_equality's mission flight)" if a.mission
             else "(ftdo, hover with the paper's disturbances)"))
    if a.installed:
        print(f"installed: {installed_build()}")

    def fig(runs: list[dict[str, float]], k: str, agg: Callable[[list[float]], float]) -> float | None:
        vals = [r[k] for r in runs if k in r]
        return agg(vals) if vals else None

    for agg_name, agg in (("median over runs", statistics.median), ("best run", min)):
        head = f"{agg_name:22s} {'this tree µs':>13s}"
        if a.ref:
            head += f" {a.ref + ' µs':>14s} {'ratio':>7s}"
        if a.installed:
            head += f" {'installed µs':>13s} {'inst/tree':>9s}"
        print(head)
        for k in keys:
            c = fig(cur, k, agg)
            assert c is not None  # the tree runs pure: everything is timed
            line = f"  {k.replace('_', ' '):20s} {c:13.2f}"
            if a.ref:
                rv = fig(ref, k, agg)
                line += f" {rv:14.2f} {c / rv:7.2f}" if rv is not None else f" {'n/a':>14s} {'':7s}"
            if a.installed:
                iv = fig(inst, k, agg)
                line += f" {iv:13.2f} {iv / c:9.2f}" if iv is not None else f" {'not timed':>13s} {'':9s}"
            print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
