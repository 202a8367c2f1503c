"""`coax-sitl sweep --batched`: each variation flown as a world of a batch scores the same metrics
as the per-process sweep's flight of that variation (the real one-process autopilot path), within
1e-6 relative; scenarios the batch cannot fly are refused with one line."""

from __future__ import annotations

import argparse
import math
from typing import Any

import pytest

from sitl_tools.scenario import find_scenario, load_scenario, load_scenario_file
from sitl_tools.sweep import SweepSpec, run_variation, sweep
from sitl_tools.sweep_batched import run_batch, sweep_batched
from sitl_tools.sweep_cli import add_sweep_arguments, cmd_sweep

#: wall-clock fields (not flight results)
WALL = {"wall_time_s", "realtime_factor", "batched"}


def _cut(name: str, duration: float) -> Any:
    """A shipped scenario cut to `duration` s, the metrics window its last two thirds (past the
    force profile's x onset and the moment onsets at 10 s)."""
    scn = load_scenario_file(find_scenario(name))
    d = dict(scn.data)
    d.update(duration=duration, metrics={"window": [duration / 3, duration]})
    return load_scenario(d, scn.file, scn.base_dir)


def _diffs(a: Any, b: Any, path: str = "") -> list[str]:
    """Paths where a and b differ (floats: by more than 1e-6 relative)."""
    if isinstance(a, dict):
        if set(a) - WALL != set(b) - WALL:
            return [f"{path}: keys {sorted(set(a) ^ set(b))}"]
        return [d for k in a if k not in WALL for d in _diffs(a[k], b[k], f"{path}.{k}")]
    if isinstance(a, list):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} vs {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True)) for d in _diffs(x, y, f"{path}[{i}]")]
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) and math.isnan(b):
            return []
        return [] if abs(a - b) <= 1e-6 * max(abs(a), abs(b)) else [f"{path}: {a!r} vs {b!r}"]
    return [] if a == b else [f"{path}: {a!r} vs {b!r}"]


@pytest.mark.parametrize("name", ["paper_b", "paper_e", "wind_gust"])  # wind_gust: waypoints, wind, gusts, drag
def test_batched_metrics_equal_the_per_process_runs(name):
    scn = _cut(name, 12.0)
    spec = SweepSpec.from_node(scn.sweep)
    seeds = [1, 2, 3]
    batched = run_batch(scn, spec, seeds, batch_size=2)  # two batches: 2 worlds, then 1
    assert [r["batched"] for r in batched] == [True] * 3
    for seed, b in zip(seeds, batched, strict=True):
        p = run_variation(scn, spec, seed)
        assert b["seed"] == p["seed"] == seed
        assert _diffs(p, b) == [], f"seed {seed}"
        # the comparison is not vacuous: the flights differ from seed to seed, and fly the window
        assert p["ticks"] == 6000 and p["disturbance_estimate_rms"] is not None
    assert len({r["rms_norm_m"] for r in batched}) == 3


def test_the_sweep_summary_is_the_same_batched(tmp_path):
    scn = _cut("paper_b", 6.0)
    local = sweep(scn, 3, workers=1)
    batched = sweep_batched(scn, 3, workers=2)
    assert _diffs(local["summary"], batched["summary"]) == []
    assert batched["batched"] == {"worlds": 3, "batch_size": 512, "left_seeds": [], "fallback_seeds": []}


def _cli(argv: list[str]) -> int:
    p = argparse.ArgumentParser()
    add_sweep_arguments(p)
    return cmd_sweep(p.parse_args(argv))


@pytest.mark.parametrize(("name", "why"), [
    ("paper_b_ekf", "estimator 'ekf'"),
    ("paper_c", "state sensor has noise"),
])
def test_scenarios_the_batch_cannot_fly_are_refused_in_one_line(name, why, capsys):
    assert _cli([name, "--runs", "2", "--batched"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and why in err and err.startswith("coax-sitl sweep: error: --batched:")


def test_a_world_flown_into_the_ground_scores_as_the_per_process_flight_with_its_contact():
    """The batch has the simulator's ground contact (docs/batch.md#ground-contact): a set-point
    below the ground flies the vehicle into it; the batched run's metrics, crash fields
    included, equal the per-process run's (which flies the real autopilot and simulator)."""
    scn = _cut("paper_b", 6.0)
    d = dict(scn.data)
    d["reference"] = {"type": "setpoint", "pos": [0.0, 0.0, -1.0], "yaw": 0.0}  # into the ground
    scn = load_scenario(d, scn.file, scn.base_dir)
    spec = SweepSpec.from_node(scn.sweep)
    (r,) = run_batch(scn, spec, [1])
    assert r["batched"] is True
    p = run_variation(scn, spec, 1)
    assert _diffs(p, r) == []
    # not vacuous: the whole 6 s flown, the ground holding it 1 m above the set-point (no crash)
    assert p["ticks"] == 3000 and p["crashed"] is False and 0.99 < r["rms_norm_m"] < 1.01


@pytest.mark.slow
def test_paper_b_full_60_s_batched_against_per_process():
    """The whole 60 s of case b, seeds 1–3: seed 1 hits the ground at ≈ 36 s (a failure both
    ways, flown on with the ground contact in both); all three equal in every metric."""
    scn = load_scenario_file(find_scenario("paper_b"))
    spec = SweepSpec.from_node(scn.sweep)
    batched = run_batch(scn, spec, [1, 2, 3])
    assert [r["batched"] for r in batched] == [True, True, True]
    for seed, b in zip([1, 2, 3], batched, strict=True):
        p = run_variation(scn, spec, seed)
        assert _diffs(p, b) == [], f"seed {seed}"
    assert not batched[0]["success"] and batched[1]["ticks"] == 30000
