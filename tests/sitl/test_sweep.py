"""`coax-sitl sweep`: seeded variations summarised; local processes and a Dask LocalCluster give
the same results for the same seeds."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import yaml

from sitl_tools.scenario import find_scenario, load_scenario, load_scenario_file
from sitl_tools.sweep import SweepSpec, summarise, sweep, variation
from sitl_tools.sweep_batched import sweep_batched
from vehicle_sim.schema import ConfigError, Node

DETERMINISTIC = ("seed", "mass_scale", "inertia_scale", "success", "rms_norm_m", "rms_error_m",
                 "max_error_m", "settling_time_s", "max_tilt_rad", "saturation_fraction", "diverged",
                 "disturbance_estimate_rms", "ticks")


@pytest.fixture(scope="module")
def short_file(tmp_path_factory):
    """Case c (noise + disturbances) cut to 12 s so the onset at 10 s is inside the window."""
    d = dict(load_scenario_file(find_scenario("paper_c")).data)
    d.update(name="sweep_c", duration=12.0, metrics={"window": [4.0, 12.0]},
             sweep={"mass_error": 0.1, "inertia_error": 0.3, "amplitude_error": 0.5,
                    "onset_jitter_s": 1.0, "success_rms_m": 0.2})
    p = tmp_path_factory.mktemp("sweep") / "sweep_c.yaml"
    p.write_text(yaml.safe_dump(d), encoding="utf-8")
    return str(p)


def _key(results):
    return [{k: r[k] for k in DETERMINISTIC} for r in results]


def test_variations_are_seeded_and_stay_inside_the_ranges(short_file):
    scn = load_scenario_file(short_file)
    spec = SweepSpec.from_node(scn.sweep)
    d1, p1 = variation(scn, spec, 5)
    d2, p2 = variation(scn, spec, 5)
    d3, _ = variation(scn, spec, 6)
    assert d1 == d2 and p1 == p2 and d1 != d3
    assert d1["seed"] == 5  # the noise streams follow the variation's seed
    assert 0.9 <= d1["mismatch"]["mass_scale"] <= 1.1
    assert all(1.5 * 0.7 <= s <= 1.5 * 1.3 for s in d1["mismatch"]["inertia_scale"])
    force = d1["disturbances"][0]
    assert all(0.5 <= a <= 1.5 for a in force["amplitude"])  # defaults [1, 1, 1] ± 50 %
    assert all(abs(o - o0) <= 1.0 for o, o0 in zip(force["onsets"], (10.0, 30.0, 40.0), strict=True))
    load_scenario(d1, scn.file, scn.base_dir)  # every variation is a valid scenario


def test_sweep_section_is_validated():
    with pytest.raises(ConfigError, match=r"sweep\.mass_error: must be in \[0, 0.8\]"):
        SweepSpec.from_node(Node({"mass_error": 2.0}, "s.yaml", "sweep"))


def test_local_sweep_cli_summarises_4_runs(short_file, tmp_path):
    out = tmp_path / "sweep.json"
    p = subprocess.run([sys.executable, "-m", "sitl_tools.sitl", "sweep", short_file, "--runs", "4",
                        "--workers", "2", "--out", str(out)],
                       capture_output=True, text=True, timeout=300, check=False)
    assert p.returncode == 0, p.stderr
    assert "/4 succeeded" in p.stdout
    r = json.loads(out.read_text(encoding="utf-8"))
    s = r["summary"]
    assert s["runs"] == 4 and len(r["results"]) == 4 and s["seeds"] == [1, 2, 3, 4]
    assert s["successes"] == sum(x["success"] for x in r["results"])
    assert s["rms_norm_m"]["p50"] is not None and s["rms_norm_m"]["p50"] <= s["rms_norm_m"]["p100"]
    # the variations really differ
    assert len({x["rms_norm_m"] for x in r["results"]}) == 4
    # same seeds in-process, one worker: identical results
    again = sweep(load_scenario_file(short_file), 4, workers=1)
    assert _key(again["results"]) == _key(r["results"])


def test_dask_local_cluster_gives_the_same_results(short_file):
    distributed = pytest.importorskip("distributed", reason="dask[distributed] not installed "
                                      "(pip install 'coaxpilot[dask]')")
    scn = load_scenario_file(short_file)
    local = sweep(scn, 4, workers=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        remote = sweep(scn, 4, engine="dask", address=cluster.scheduler_address)
    assert _key(remote["results"]) == _key(local["results"])
    assert remote["summary"] == local["summary"]


def test_summary_counts_diverged_runs_as_failures():
    rs = [{"seed": 1, "success": True, "diverged": False, "rms_norm_m": 0.01, "max_error_m": 0.1},
          {"seed": 2, "success": False, "diverged": True, "rms_norm_m": float("nan"), "max_error_m": None}]
    s = summarise(rs, SweepSpec())
    assert s["success_rate"] == 0.5 and s["diverged"] == 1
    assert s["rms_norm_m"]["p50"] == 0.01


def test_dask_batched_hands_each_worker_one_batch(tmp_path):
    """`--batched --engine dask`: one task (a batch of seeds) per worker of the cluster, and the
    same results as the local batched sweep."""
    distributed = pytest.importorskip("distributed", reason="dask[distributed] not installed "
                                      "(pip install 'coaxpilot[dask]')")
    d = dict(load_scenario_file(find_scenario("paper_b")).data)
    d.update(name="sweep_b", duration=6.0, metrics={"window": [2.0, 6.0]})
    p = tmp_path / "sweep_b.yaml"
    p.write_text(yaml.safe_dump(d), encoding="utf-8")
    scn = load_scenario_file(str(p))
    local = sweep_batched(scn, 4, workers=1)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster.scheduler_address) as client, \
            distributed.get_task_stream(client) as ts:
        remote = sweep_batched(scn, 4, engine="dask", address=cluster.scheduler_address)
    keys = [str(t["key"]) for t in ts.data]
    assert len(keys) == 2 and all("run_batch_of" in k for k in keys), keys
    assert _key(remote["results"]) == _key(local["results"])
    assert remote["summary"] == local["summary"] and remote["batched"]["worlds"] == 4
