"""`coax-sitl sweep NAME --grid ...`: the robustness map on the batched core. A 2×2 grid of
disturbance amplitude × inertia: the sane cell succeeds, the absurd amplitude runs away and is
reported as diverged, and the map is written as JSON and PNG."""

from __future__ import annotations

import argparse
import json

import pytest
import yaml

from sitl_tools.reproduce import robustness_section
from sitl_tools.robustness import cell_data, parse_grid
from sitl_tools.scenario import find_scenario, load_scenario, load_scenario_file
from sitl_tools.sweep_cli import add_sweep_arguments, cmd_sweep


@pytest.fixture(scope="module")
def hover_file(tmp_path_factory):
    """Case b holding ξ(0) for 4 s with the force and moment profiles switched on at 1 s."""
    d = dict(load_scenario_file(find_scenario("paper_b")).data)
    d.update(name="grid_b", duration=4.0, metrics={"window": [2.0, 4.0]},
             reference={"type": "setpoint", "pos": [0.0, 0.0, 0.5], "yaw": 0.3})
    d["disturbances"] = [dict(x, onsets=[1.0, 1.0, 1.0]) for x in d["disturbances"]]
    p = tmp_path_factory.mktemp("grid") / "grid_b.yaml"
    p.write_text(yaml.safe_dump(d), encoding="utf-8")
    return str(p)


def test_grid_syntax():
    axes = parse_grid("inertia=0.5:2.0:7, mass=0.8:1.2:5")
    assert [a.key for a in axes] == ["inertia", "mass"]
    assert axes[0].values[0] == 0.5 and axes[0].values[-1] == 2.0 and len(axes[0].values) == 7
    assert parse_grid("amplitude=2")[0].values == (2.0,)
    for bad, msg in (("wind=1:2:3", "KEY one of"), ("mass=1:2", "LO:HI:N"), ("mass=0.1:2:3", r"\[0.2, 5\]"),
                     ("mass=1,mass=2", "twice"), ("mass=1,inertia=1,amplitude=1", "one or two axes"),
                     ("inertia=1:2:0", "N in 1..50")):
        with pytest.raises(ValueError, match=msg):
            parse_grid(bad)


def test_cell_data_sets_the_mismatch_and_scales_every_disturbance(hover_file):
    scn = load_scenario_file(hover_file)
    d = cell_data(scn, {"inertia": 2.0, "mass": 1.1, "amplitude": 3.0})
    assert d["mismatch"] == {"inertia_scale": [2.0, 2.0, 2.0], "mass_scale": 1.1}
    assert d["disturbances"][0]["amplitude"] == [3.0, 3.0, 3.0]
    assert d["disturbances"][1]["amplitude"] == pytest.approx([0.9, 0.9, 1.5])
    load_scenario(d, scn.file, scn.base_dir)


def test_a_2x2_map_succeeds_where_sane_and_says_diverged_where_absurd(hover_file, tmp_path, capsys):
    out, fig = tmp_path / "map.json", tmp_path / "map.png"
    p = argparse.ArgumentParser()
    add_sweep_arguments(p)
    rc = cmd_sweep(p.parse_args([hover_file, "--grid", "amplitude=0.1:100:2,inertia=1:0.1:2", "--runs", "1",
                                 "--controllers", "ftdo,pid", "--workers", "1", "--out", str(out),
                                 "--figure", str(fig)]))
    text = capsys.readouterr().out
    assert rc == 0
    r = json.loads(out.read_text(encoding="utf-8"))
    assert len(r["cells"]) == 8 and fig.stat().st_size > 10_000
    by = {(c["controller"], c["amplitude"], c["inertia"]): c for c in r["cells"]}
    for ctl in ("ftdo", "pid"):
        sane = by[(ctl, 0.1, 1.0)]
        assert sane["status"] == "ok" and sane["success_rate"] == 1.0 and sane["rms_norm_p50_m"] < 0.05
        for inertia in (1.0, 0.1):
            bad = by[(ctl, 100.0, inertia)]
            assert bad["success_rate"] == 0.0 and bad["status"] == "diverged" and bad["diverged"] == 1
    assert "diverged" in text and "ftdo: amplitude ↓, inertia →" in text
    # the same map as `coax-sitl reproduce` puts it into its report
    sec = "\n".join(robustness_section(r))
    assert sec.startswith("## Robustness map") and "fig_robustness_map.png" in sec and "diverged" in sec
    assert robustness_section(None) == []


def test_grid_bad_input_is_one_line(capsys):
    p = argparse.ArgumentParser()
    add_sweep_arguments(p)
    assert cmd_sweep(p.parse_args(["paper_b", "--grid", "mass=9:10:2"])) == 2
    assert cmd_sweep(p.parse_args(["paper_b_ekf", "--grid", "mass=1:1.1:2"])) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "mass values must be in" in err[0] and "estimator 'ekf'" in err[1]
