"""Failure injection closed loop: `coax-gcs disturb failure ...` as a process against `coax-sitl`
(two processes, real UDP, 4× real time). A rotor efficiency loss shows in the flight (the
autopilot spins that rotor up by 1/√e) and its clearing undoes it; a measurement dropout
triggers the autopilot's measurement-loss failsafe (blind descent, announced to the ground
station) and clearing it ends the blind descent in a normal landing. Both show, at the time
the simulator gave, in the simulator's log and in the autopilot's flight record (its .ulg, read
with pyulog)."""

from __future__ import annotations

import glob
import math
import os
import re
import time

import numpy as np
import pytest
from pyulog import ULog
from support.gcs_cli import Gcs, sitl_with_observer
from support.sitl_support import pick_instance, wait_for

from autopilot.ulog.topics import ARMING_STATE_STANDBY

E = 0.8  # rotor 1 efficiency


@pytest.fixture(scope="module")
def sitl(tmp_path_factory):
    # The simulator's full state (`--estimator truth --sensors ideal`), not coax-sitl's EKF
    # default: the dropout injected here is of the simulator's state sample, which the EKF never
    # reads (its measurement-loss failsafe is the truth link's); and on the EKF the vehicle does
    # not survive the rotor loss. Not the estimator's fault (measured in process on 12-17,
    # docs/estimation.md "Rotor loss"): the yaw spins up to ≈ 25 rad/s while the mixer
    # saturates, and any attitude offset between the state flown on and the truth (the EKF's
    # hover tilt error, 0.7° here) makes the spinning vehicle's tilt oscillate until it flips;
    # the estimate follows it within 3 cm. This noise-free full state has no offset, so it holds.
    yield from sitl_with_observer(tmp_path_factory.mktemp("failure_sitl"), pick_instance(45),
                                  ("--estimator", "truth", "--sensors", "ideal"))


def _injected(out: str) -> tuple[int, float]:
    """The failure number and simulated start time from the simulator's reply."""
    m = re.search(r"failure #(\d+) .* from t=([\d.]+) s", out)
    assert m, out
    return int(m.group(1)), float(m.group(2))


def _cleared(out: str) -> float:
    m = re.search(r"failures cleared at t=([\d.]+) s", out)
    assert m, out
    return float(m.group(1))


def _wait(g: Gcs, cond, timeout: float, what: str) -> None:
    g.obs.drain()
    g.obs.wait_until(cond, timeout, what)


def _settle(g: Gcs, sim_s: float) -> None:
    """Let `sim_s` simulated seconds pass (on the vehicle's clock, from its telemetry)."""
    tm = g.obs.tm
    _wait(g, lambda tm: True, 5, "telemetry")
    t0 = tm.time_boot_s
    g.obs.wait_until(lambda tm: tm.time_boot_s > t0 + sim_s, 60, "settling")


@pytest.mark.xfail(strict=False, reason=(
    "open since the ground contact (issue 28): the noise-free full state held rotor 1 at 80 % "
    "only because its hover was exactly level and symmetric (docs/estimation.md, Rotor loss); a "
    "take-off from the gear leaves it a hair off: at e = 0.8 it flips within 1 s, at 0.95 it holds "
    "but flies away once the failure is cleared (1 km in 35 s, 2026-12-24). The dropout half is "
    "tests/unit/test_blind.py's and test_landing_ground.py's"))
def test_rotor_loss_and_dropout_act_and_clear(sitl):
    g, d, p = sitl
    g.run("param", "set", "FS_BLIND_VZ", "0.1")  # a slow blind descent: time to clear it
    g.run("arm")
    g.run("takeoff", "3", "--wait")
    _settle(g, 5.0)

    # rotor 1 at 80 %: its wrench is e κ Ω1² (eqs. 2–3), so the autopilot's integral action
    # (ϑ) settles where Ω1 = Ω1,0 / √e and Ω2 is unchanged (checked on the flight's ULog
    # below: per-tick commands, not 5 Hz wall-clock telemetry samples)
    out = g.run("disturb", "failure", "rotor", "--rotor", "1", "--efficiency", repr(E)).stdout
    n_rotor, t_rotor = _injected(out)
    _settle(g, 10.0)
    assert math.dist(g.obs.tm.pos_ned, (0.0, 0.0, -3.0)) < 0.1  # and it still holds
    t_rotor_off = _cleared(g.run("disturb", "failure-off", f"#{n_rotor}").stdout)
    _settle(g, 10.0)

    # measurement dropout: the autopilot's measurement-loss failsafe takes over
    since = time.monotonic()
    out = g.run("disturb", "failure", "dropout").stdout
    n_drop, t_drop = _injected(out)
    _wait(g, lambda tm: any(t.startswith("Blind descent at") for t in g.obs.recent_text(since, 7)),
          30, "the blind descent")
    assert any(t.startswith("Failsafe: measurement lost") for t in g.obs.recent_text(since, 7))
    t_off = _cleared(g.run("disturb", "failure-off", "dropout").stdout)
    _wait(g, lambda tm: any("Measurement back" in t for t in g.obs.recent_text(since, 7)), 30,
          "the measurement back")
    _wait(g, lambda tm: not tm.armed and tm.landed_state == 1, 120, "landed and disarmed")
    assert "Landed" in g.obs.recent_text(since, 7)

    # the simulator's log: each failure at the simulated time its reply gave
    log = p.text()
    assert f"failure injected at t={t_rotor:.3f} s: rotor_efficiency#{n_rotor}" in log
    assert f"failure cleared at t={t_rotor_off:.3f} s: rotor_efficiency#{n_rotor}" in log
    assert f"failure injected at t={t_drop:.3f} s: meas_dropout#{n_drop}" in log
    assert f"failure cleared at t={t_off:.3f} s: meas_dropout#{n_drop}" in log

    # the flight's ULog (the default record): the per-tick commands (mixer_status, every tick)
    # and the dropout as a measurement time stamp standing still at the injection
    # (vehicle_local_position.timestamp_sample, 100 Hz)
    logs = str(d / "logs")
    assert not glob.glob(os.path.join(logs, "*.csv"))  # no per-tick CSV without --csv

    def ulgs() -> list[str]:
        return glob.glob(os.path.join(logs, "*.ulg"))

    def whole() -> bool:  # the flight ended at disarming; its last records are on disk
        if len(ulgs()) != 1:
            return False
        st = ULog(ulgs()[0], ["vehicle_status"]).get_dataset("vehicle_status").data
        return st["arming_state"][-1] == ARMING_STATE_STANDBY  # the disarm's record

    wait_for(whole, 10, "the flight's .ulg")
    u = ULog(ulgs()[0], ["mixer_status", "vehicle_local_position"])
    mx = u.get_dataset("mixer_status").data
    lp = u.get_dataset("vehicle_local_position").data
    assert mx["timestamp"][-1] * 1e-6 > t_off + 1.0
    t = mx["timestamp"] * 1e-6
    w1_cmd, w2_cmd = mx["omega_cmd[0]"].astype(np.float64), mx["omega_cmd[1]"].astype(np.float64)
    t_lp, tm_ = lp["timestamp"] * 1e-6, lp["timestamp_sample"] * 1e-6

    def mean(col, t0, t1):
        v = [w for a, w in zip(t, col, strict=True) if t0 < a < t1]
        assert v, (t0, t1)
        return sum(v) / len(v)

    w1, w2 = mean(w1_cmd, t_rotor - 2.0, t_rotor), mean(w2_cmd, t_rotor - 2.0, t_rotor)
    assert mean(w1_cmd, t_rotor + 8.0, t_rotor_off) / w1 == pytest.approx(1 / math.sqrt(E), rel=0.01)
    assert mean(w2_cmd, t_rotor + 8.0, t_rotor_off) / w2 == pytest.approx(1.0, abs=0.01)
    assert mean(w1_cmd, t_rotor_off + 8.0, t_drop) / w1 == pytest.approx(1.0, abs=0.01)
    assert mean(w2_cmd, t_rotor_off + 8.0, t_drop) / w2 == pytest.approx(1.0, abs=0.01)
    during = [m for a, m in zip(t_lp, tm_, strict=True) if t_drop + 0.05 < a < t_off - 0.05]
    assert during and max(during) <= t_drop + 0.005
    after = [a - m for a, m in zip(t_lp, tm_, strict=True) if t_off + 0.2 < a]
    assert after and max(after) < 0.02
    before = [a - m for a, m in zip(t_lp, tm_, strict=True) if a < t_drop - 0.01]
    assert max(before) < 0.02
