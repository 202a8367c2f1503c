"""SITL throughput and real-time jitter (issue 4 benchmark).

Setup: 1 kHz physics, 500 Hz control and exchanges, ftdo controller, the paper's normalized
force and moment disturbances with ΔJ = 0.5 J, the vehicle taking off to 1.5 m and hovering.

(a) one process (`gcs_tools.inprocess`): simulated seconds per wall second;
(b) two processes over UDP lockstep (coax-sim --speed 0 + coax-autopilot): the same, as the
    autopilot reports it (first exchange → last), logs and GCS links on as in normal use;
(c) real time (--speed 1): control-tick lateness p50/p99/max and missed ticks, from the
    flight CSV's per-tick columns: at normal priority, with SCHED_FIFO (--rt-priority, needs
    root/CAP_SYS_NICE), and with SCHED_FIFO but without the MAVLink services (--no-gcs), which
    shows what the ground-station work after each tick costs the next one.

    python bench/sitl_rtf.py                      # (a), (b): 3 × 60 s each; (c): 60 s
    python bench/sitl_rtf.py --duration 20 --rt-duration 10 --runs 3

Prints medians of the runs and the ratio (a)/(b) measured in the same run.
"""

from __future__ import annotations

import argparse
import csv
import glob
import os
import re
import socket
import statistics
import subprocess
import sys
import tempfile

from gcs_tools.inprocess import run_inprocess
from vehicle_sim.link_protocol import endpoints

SCENARIO = """\
name: bench-hover-paper-disturbances
inertia_scale: 1.5
disturbances:
  - {type: paper_force, reading: normalized}
  - {type: paper_moment, reading: normalized}
"""
SCRIPT = "t=0 arm; t=0.2 takeoff 1.5"


def _free_instance(start: int = 90) -> int:
    for n in range(start, start + 9):
        ep = endpoints(n)
        ok = True
        for port in (ep.sim_port, ep.gcs_local, ep.api_local):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                s.bind(("0.0.0.0", port))
            except OSError:
                ok = False
            finally:
                s.close()
        if ok:
            return n
    raise RuntimeError("no free instance for the benchmark")


def one_process(scenario: str, duration: float) -> float:
    res = run_inprocess(duration, SCRIPT, scenario, keep_rows=False)
    return res.real_time_factor


def two_process(scenario: str, duration: float, speed: float, log_dir: str,
                rt_priority: int = 0, extra: tuple[str, ...] = ()) -> tuple[float, str]:
    """Run both processes; return (the autopilot's simulated s per wall s, its log text)."""
    n = _free_instance()
    prio = ["--rt-priority", str(rt_priority)]
    sim = subprocess.Popen([sys.executable, "-m", "vehicle_sim.server", "--instance", str(n),
                            "--speed", repr(speed), "--scenario", scenario, "--log-level", "WARNING",
                            *prio])
    try:
        ap = subprocess.run(
            [sys.executable, "-m", "autopilot.app", "--instance", str(n), "--speed", repr(speed),
             "--script", SCRIPT, "--duration", repr(duration), "--log-dir", log_dir, *prio, *extra],
            capture_output=True, text=True, timeout=duration / max(speed, 0.05) + 120)
    finally:
        sim.terminate()
        sim.wait(10)
    m = re.search(r"\(([\d.]+)× real time\)", ap.stderr)
    if ap.returncode != 0 or m is None:
        raise RuntimeError(f"autopilot failed (rc {ap.returncode}):\n{ap.stderr[-2000:]}")
    return float(m.group(1)), ap.stderr


def lateness(log_dir: str) -> tuple[list[float], int, int]:
    """(per-tick lateness [s], missed ticks, ticks) from the newest flight CSV."""
    path = max(glob.glob(os.path.join(log_dir, "*.csv")), key=os.path.getmtime)
    with open(path, newline="") as fh:
        r = csv.reader(fh)
        h = next(r)
        il, im = h.index("tick_lateness"), h.index("ticks_missed")
        late, missed, n = [], 0, 0
        for row in r:
            n += 1
            v = float(row[il])
            if v == v:
                late.append(v)
            missed = int(float(row[im]))
    return late, missed, n


def codec_us(n: int = 20000) -> tuple[float, float]:
    """µs per exchange for the link's encoding (sim: HIL_SENSOR + ODOMETRY out, controls in;
    autopilot: the reverse): this codec vs pymavlink's objects (reused) and parser."""
    import math
    import timeit
    from types import SimpleNamespace

    from pymavlink.dialects.v20 import common as mavlink

    from vehicle_sim import link_protocol as lp

    meas = SimpleNamespace(t=0.002, pos=(1.0, 2.0, 3.0), vel=(0.1, 0.2, 0.3),
                           euler=(0.1, 0.2, 0.3), rates=(0.01, 0.02, 0.03))
    enc, dec = lp.MeasurementEncoder(), lp.MeasurementDecoder()
    aenc, adec = lp.ActuatorEncoder(), lp.ActuatorDecoder()
    k = [0]

    def ours() -> None:
        k[0] += 1
        meas.t = k[0] * 0.002
        m = dec.decode(enc.encode(k[0] * 2000, meas, (0.0, 0.0, 9.8), (0.0, 0.0, 0.0), 3.0))
        adec.decode(aenc.encode(m.time_usec, 0.6, 0.7, 0.1, -0.1, True))

    mav = mavlink.MAVLink(None, 1, 191)
    rx = mavlink.MAVLink(None)
    nan21 = [math.nan] + [0.0] * 20
    sensor = mavlink.MAVLink_hil_sensor_message(0, 0, 0, 9.8, 0, 0, 0, 0.2, 0, 0.4, 950.0, 0, 491.0, 15.0, 0x1FFF, 0)
    odom = mavlink.MAVLink_odometry_message(0, 1, 12, 1, 2, 3, [1, 0, 0, 0], 0.1, 0.2, 0.3, 0.01, 0.02, 0.03,
                                            nan21, nan21, 0, 6, 100)
    ctl = mavlink.MAVLink_hil_actuator_controls_message(0, [0.6, 0.7, 0.1, -0.1] + [0.0] * 12, 128, 1)

    def pym() -> None:
        k[0] += 1
        sensor.time_usec = odom.time_usec = k[0] * 2000
        rx.parse_buffer(sensor.pack(mav) + odom.pack(mav))
        ctl.time_usec = k[0] * 2000
        rx.parse_buffer(ctl.pack(mav))

    a = min(timeit.repeat(ours, number=n, repeat=5)) / n * 1e6
    b = min(timeit.repeat(pym, number=n, repeat=5)) / n * 1e6
    return a, b


def pct(xs: list[float], p: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(round(p / 100.0 * (len(s) - 1))))]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated s per (a)/(b) run")
    ap.add_argument("--rt-duration", type=float, default=60.0, help="simulated s of run (c)")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--skip-rt", action="store_true", help="skip (c)")
    ap.add_argument("--rt-priority", type=int, default=10,
                    help="also run (c) with this SCHED_FIFO priority (0 = only normal priority)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        scen = os.path.join(tmp, "scenario.yaml")
        with open(scen, "w") as fh:
            fh.write(SCENARIO)
        a_runs, b_runs = [], []
        for k in range(args.runs):  # interleaved, so both see the same machine load
            a_runs.append(one_process(scen, args.duration))
            b_runs.append(two_process(scen, args.duration, 0.0, os.path.join(tmp, f"b{k}"))[0])
            print(f"run {k + 1}: (a) {a_runs[-1]:.2f}×  (b) {b_runs[-1]:.2f}×", flush=True)
        a, b = statistics.median(a_runs), statistics.median(b_runs)
        print(f"(a) one process:             {a:6.2f} simulated s per wall s (median of {args.runs}; target ≥ 25)")
        print(f"(b) two processes, UDP lock: {b:6.2f} simulated s per wall s (median of {args.runs}; target ≥ 12)")
        print(f"    ratio (a)/(b): {a / b:.2f}")
        ours, pym = codec_us()
        print(f"    link encoding per exchange (4 frames out and in): {ours:.1f} µs with this codec, "
              f"{pym:.1f} µs with pymavlink objects + parser (ratio {pym / ours:.2f})")
        if not args.skip_rt:
            cases = [(0, ())]
            if args.rt_priority:
                cases += [(args.rt_priority, ()), (args.rt_priority, ("--no-gcs",))]
            for prio, extra in cases:
                d = os.path.join(tmp, f"c{prio}{len(extra)}")
                log = two_process(scen, args.rt_duration, 1.0, d, prio, extra)[1]
                late, missed, n = lateness(d)
                ms = [x * 1e3 for x in late]
                how = "normal priority" if prio == 0 else (
                    f"SCHED_FIFO {prio}" if "SCHED_FIFO" in log else f"SCHED_FIFO {prio} REFUSED")
                how += ", no GCS services" if extra else ", GCS services on"
                print(f"(c) real time, {args.rt_duration:g} s, {n} ticks, {how}: lateness "
                      f"p50 {pct(ms, 50):.3f} ms, p99 {pct(ms, 99):.3f} ms, max {max(ms):.3f} ms; "
                      f"missed ticks {missed} (target p99 ≤ 1 ms, none missed)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
