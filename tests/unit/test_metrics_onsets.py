"""The peak error after each disturbance onset: what the metrics window leaves out."""

from __future__ import annotations

import numpy as np

from sitl_tools.metrics import peaks_after_onsets
from sitl_tools.scenario import find_scenario, load_scenario_file


def test_peak_after_each_onset_is_the_segment_maximum():
    t = np.arange(0.0, 50.0, 0.002)
    e = np.full(t.size, 0.01)
    e[(t >= 11.0) & (t < 11.01)] = 0.3  # the transient after the 10 s onset
    e[(t >= 35.0) & (t < 35.01)] = 0.05
    got = peaks_after_onsets(t, e, (10.0, 30.0, 40.0))
    assert [p["onset_s"] for p in got] == [10.0, 30.0, 40.0]
    assert got[0]["max_error_m"] == 0.3 and abs(got[0]["at_s"] - 11.0) < 1e-9
    assert got[1]["max_error_m"] == 0.05 and abs(got[1]["at_s"] - 35.0) < 1e-9
    assert got[2]["max_error_m"] == 0.01


def test_onset_past_the_run_or_diverged_has_no_peak():
    t = np.arange(0.0, 5.0, 0.01)
    e = np.zeros(t.size)
    e[-1] = np.nan
    got = peaks_after_onsets(t, e, (2.0, 9.0))
    assert got[0]["max_error_m"] is None  # a NaN in the segment: diverged, no number
    assert got[1] == {"onset_s": 9.0, "max_error_m": None, "at_s": None}


def test_paper_scenarios_know_their_onsets():
    onsets = load_scenario_file(find_scenario("paper_b")).metrics.onsets
    assert onsets == (10.0, 30.0, 40.0)  # force x/y/z at 10/30/40 s, moments at 10 s
    assert load_scenario_file(find_scenario("wind_gust")).metrics.onsets == (5.0,)
