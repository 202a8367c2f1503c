"""SITL throughput and real-time jitter (the figures of docs/benchmarks.md).

Setup: 1 kHz physics, 500 Hz control and exchanges, ftdo controller, the paper's normalized
force and moment disturbances with ΔJ = 0.5 J, the vehicle taking off to 1.5 m and hovering.

(a) one process (`sitl_tools.inprocess`): simulated seconds per wall second;
(b) two processes over UDP lockstep (coax-sim --speed 0 + coax-autopilot): the same, as the
    autopilot reports it (first exchange → last), logs and GCS links on as in normal use;
(c) real time (--speed 1): control-tick lateness p50/p99/max and missed ticks per minute, from
    the flight ULog's tick_timing topic: as started by default (each process sleeps between
    exchanges), with both on one core handing it to each other (`--cpu N`, busy-waiting), and
    with SCHED_FIFO (--rt-priority, needs root/CAP_SYS_NICE). Against the machine's own floor,
    measured in the same run: a bare loop with nothing to do but meet a 2 ms deadline for as
    long, once sleeping to it and once busy-waiting (alone on the core `--cpu` uses; and two such
    loops at once): the deadlines it misses are the ones no program here can meet. And the
    default mode's own floor: two processes with no work exchanging a datagram at each 2 ms
    deadline, both sleeping (`exchange_floor`), whose lateness p99 is the least the default
    mode's can be. The host's stalls come in bursts, so each case flies right after its floor,
    in `--rt-rounds` rounds; the missed ticks are also counted as stalls (runs of misses), whose
    ratio to the floor's comes with a 95 % interval. `--rt-inject MS` also makes stalls of a known
    length on the `--cpu` core (a SCHED_FIFO busy loop) in a floor and a `--cpu` flight: the
    ticks a stall costs the SITL against what it costs the loop with no work.

    python bench/sitl_rtf.py                      # (a), (b): 3 × 60 s each; (c): 60 s
    python bench/sitl_rtf.py --duration 20 --rt-duration 10 --runs 3
    python bench/sitl_rtf.py --skip-rt --python /other/venv/bin/python   # (a) under two interpreters
    python bench/sitl_rtf.py --runs 1 --rt-priority 0 --two-vehicles     # and two vehicles at once
    python bench/sitl_rtf.py --skip-rt --tree /tmp/before   # (a), (b) also from another source tree
    python bench/sitl_rtf.py --skip-rt --installed /tmp/old-venv/bin/python   # (a) also on that venv's build
    python bench/sitl_rtf.py --duration 5 --runs 1 --estimator ekf   # (c) on the EKF (coax-sitl's default)
    python bench/sitl_rtf.py --skip-ab --rt-duration 120 --rt-rounds 6 --rt-python /tmp/old/bin/python
    python bench/sitl_rtf.py --skip-ab --rt-case cpu --rt-duration 1200 --rt-rounds 60   # --cpu only, long
    python bench/sitl_rtf.py --skip-ab --rt-case cpu --rt-duration 40 --rt-rounds 2 --rt-inject 10

`--tree DIR` runs (a) and (b) also from the source tree DIR (e.g. `git worktree add /tmp/before
HEAD~5`), interleaved with this tree's runs, and prints this tree's ratio to it: how a change
moved the throughput, measured in one run on the same machine load. Both sides import source,
so both are pure: to compare two compiled builds, `--installed PYTHON` runs (a) also under that
interpreter's installed build (e.g. a venv with an older commit `pip install`ed), interleaved;
run this script from outside the tree, so that its own side is the installed build too.

Prints medians of the runs and the ratio (a)/(b) measured in the same run.
"""

from __future__ import annotations

import argparse
import glob
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

from simlink.ports import endpoints
from sitl_tools.inprocess import run_inprocess
from sitl_tools.launcher import check_ports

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
        if check_ports(endpoints(n)) is None:
            return n
    raise RuntimeError("no free instance for the benchmark")


def one_process(scenario: str, duration: float) -> float:
    res = run_inprocess(duration, SCRIPT, scenario, keep_rows=False)
    return res.real_time_factor


ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def one_process_under(python: str, scenario: str, duration: float, tree: str = ROOT) -> float:
    """(a) in a child process run by `python` (its environment must have this project's
    requirements) with the source `tree` first on its path (the in-process runner is looked up
    where either layout of the packages has it)."""
    code = ("import sys; sys.path.insert(0, sys.argv[1])\n"
            "import os\n"
            "if os.path.isdir(os.path.join(sys.argv[1], 'sitl_tools')):\n"
            "    from sitl_tools.inprocess import run_inprocess\n"
            "else:  # the layout before sitl_tools/ was split from gcs_tools/\n"
            "    from gcs_tools.inprocess import run_inprocess\n"
            f"r = run_inprocess(float(sys.argv[3]), {SCRIPT!r}, sys.argv[2], keep_rows=False)\n"
            "print(r.real_time_factor)\n")
    out = subprocess.run([python, "-c", code, tree, scenario, repr(duration)],
                         capture_output=True, text=True, cwd=tree)
    if out.returncode != 0:
        raise RuntimeError(f"{python}: (a) failed:\n{out.stderr[-2000:]}")
    return float(out.stdout.split()[-1])


def _installed_only_env() -> dict[str, str]:
    """This environment without PYTHONPATH: a child then imports its interpreter's installed build."""
    return {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}


def one_process_installed(python: str, scenario: str, duration: float) -> float:
    """(a) in a child process run by `python` from a scratch directory, nothing put on its path:
    that environment's installed build (another venv's compiled build, e.g. an older commit's)."""
    code = ("import sys\n"
            "from sitl_tools.inprocess import run_inprocess\n"
            f"r = run_inprocess(float(sys.argv[2]), {SCRIPT!r}, sys.argv[1], keep_rows=False)\n"
            "print(r.real_time_factor)\n")
    env = _installed_only_env()
    with tempfile.TemporaryDirectory() as cwd:
        out = subprocess.run([python, "-c", code, scenario, repr(duration)], capture_output=True,
                             text=True, cwd=cwd, env=env)
    if out.returncode != 0:
        raise RuntimeError(f"{python}: (a) failed:\n{out.stderr[-2000:]}")
    return float(out.stdout.split()[-1])


#: what the autopilot flies on: the full state (the paper's assumption, every figure of this
#: bench since the start) or, with --estimator ekf, coax-sitl's default: the EKF on the `rtk`
#: sensors (bench/estimator_tick.py costs the estimator alone)
ESTIMATORS = {"truth": ((), ("--estimator", "truth", "--script", SCRIPT)),
              # arming waits for the filter's alignment (≈ 1.5 s simulated: bench/arming_time.py)
              "ekf": (("--sensors", "rtk"), ("--estimator", "ekf", "--script",
                                             "t=2.5 arm; t=2.7 takeoff 1.5"))}


def two_process(scenario: str, duration: float, speed: float, log_dir: str,
                both: tuple[str, ...] = (), instance: int | None = None,
                tree: str | None = None, estimator: str = "truth",
                python: str | None = None) -> tuple[float, str]:
    """Run both processes (`both`: options given to each), from the source `tree` (default:
    the installed one), or under the installed build of interpreter `python` (run from the
    log directory, nothing on its path); return (the autopilot's simulated s per wall s, its
    log text)."""
    n = _free_instance() if instance is None else instance
    env = None if tree is None else dict(os.environ, PYTHONPATH=tree)
    cwd = tree
    if python is not None:
        os.makedirs(log_dir, exist_ok=True)
        env, cwd = _installed_only_env(), log_dir
    exe = python or sys.executable
    sim_opts, ap_opts = ESTIMATORS[estimator]
    sim = subprocess.Popen([exe, "-m", "vehicle_sim.server", "--instance", str(n),
                            "--speed", repr(speed), "--scenario", scenario, "--log-level", "WARNING",
                            *sim_opts, *both], env=env, cwd=cwd)
    try:
        ap = subprocess.run(
            [exe, "-m", "autopilot.app", "--instance", str(n), "--speed", repr(speed),
             *ap_opts, "--duration", repr(duration), "--log-dir", log_dir, *both],
            capture_output=True, text=True, timeout=duration / max(speed, 0.05) + 120,
            env=env, cwd=cwd)
    finally:
        sim.terminate()
        sim.wait(10)
    m = re.search(r"\(([\d.]+)× real time\)", ap.stderr)
    if ap.returncode != 0 or m is None:
        raise RuntimeError(f"autopilot failed (rc {ap.returncode}):\n{ap.stderr[-2000:]}")
    return float(m.group(1)), ap.stderr


#: misses closer together than this [s] are one stall (the ULog samples the counter at 100 Hz)
STALL_GAP_S = 0.02


def stalls_of(miss_times: list[float]) -> int:
    """Runs of misses (times [s], ascending) with gaps of at most `STALL_GAP_S`: one host stall
    of 40 ms misses 20 ticks, so the missed-tick counts come in clusters."""
    return sum(1 for k, t in enumerate(miss_times) if k == 0 or t - miss_times[k - 1] > STALL_GAP_S)


def lateness(log_dir: str) -> tuple[list[float], int, int]:
    """(lateness samples [s], missed ticks, stalls) from the newest flight's ULog: tick_timing
    is logged at 100 Hz (every 5th tick; docs/logs.md), so the percentiles are of a sample and
    the missed ticks (a counter) are exact; the stalls (`stalls_of`) are of the samples at which
    the counter grew."""
    from pyulog import ULog

    path = max(glob.glob(os.path.join(log_dir, "*.ulg")), key=os.path.getmtime)
    d = ULog(path, ["tick_timing"]).get_dataset("tick_timing").data
    late = [float(v) * 1e-6 for v in d["lateness_us"] if v == v]
    m, ts = d["ticks_missed"], d["timestamp"]
    grew = [float(ts[k]) * 1e-6 for k in range(1, len(m)) if m[k] > m[k - 1]]
    return late, int(m[-1]), stalls_of(grew)


def per_minute(missed: int, seconds: float) -> float:
    return missed * 60.0 / seconds


def lateness_text(log_dir: str, seconds: float) -> str:
    """p50/p99/max lateness and missed ticks per minute of the newest flight in `log_dir`."""
    late, missed, _ = lateness(log_dir)
    ms = [x * 1e3 for x in late]
    return (f"lateness ({len(ms)} samples) p50 {pct(ms, 50):.3f} ms, p99 {pct(ms, 99):.3f} ms, "
            f"max {max(ms):.3f} ms; missed ticks {missed} = {per_minute(missed, seconds):.1f}/min")


def two_vehicles(scenario: str, duration: float, log_dir: str,
                 options: tuple[tuple[str, ...], tuple[str, ...]]) -> list[str]:
    """Two SITL instances flying at once in real time (`options` for each vehicle's two
    processes); the lateness line of each."""
    import threading

    first = _free_instance()
    pair = (first, _free_instance(first + 1))
    dirs = [os.path.join(log_dir, f"v{i}") for i in range(2)]
    errors: list[BaseException] = []

    def fly(i: int) -> None:
        try:
            two_process(scenario, duration, 1.0, dirs[i], options[i], instance=pair[i])
        except BaseException as e:  # noqa: BLE001 - reported after both are done
            errors.append(e)

    threads = [threading.Thread(target=fly, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    if errors:
        raise errors[0]
    return [lateness_text(d, duration) for d in dirs]


def codec_us(n: int = 20000) -> tuple[float, float]:
    """µs per exchange for the link's encoding (sim: HIL_SENSOR + ODOMETRY out, controls in;
    autopilot: the reverse): this codec vs pymavlink's objects (reused) and parser."""
    import math
    import timeit
    from types import SimpleNamespace

    from pymavlink.dialects.v20 import common as mavlink

    from simlink import actuation, measurement

    meas = SimpleNamespace(t=0.002, pos=(1.0, 2.0, 3.0), vel=(0.1, 0.2, 0.3),
                           euler=(0.1, 0.2, 0.3), rates=(0.01, 0.02, 0.03))
    enc, dec = measurement.MeasurementEncoder(), measurement.MeasurementDecoder()
    aenc, adec = actuation.ActuatorEncoder(), actuation.ActuatorDecoder()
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


def deadline_floor(duration: float, busy: bool, pairs: int = 1,
                   cpu: int | None = None) -> list[tuple[int, int]]:
    """(deadlines missed, stalls) for each of `pairs` loops with no work at once, with a 2 ms
    deadline for `duration` s, missed if more than 2 ms late, sleeping to each (as a process
    does by default) or busy-waiting with sched_yield (as `--cpu` does); on core `cpu` only
    when given (the core a `--cpu` run uses: the host's stalls differ from one virtual core to
    the other). Stalls by `stalls_of`, of the missed deadlines' times."""
    code = (
        "import os, sys, time\n"
        "busy, n = sys.argv[1] == '1', int(float(sys.argv[2]) * 500)\n"
        "if len(sys.argv) > 3:\n"
        "    os.sched_setaffinity(0, {int(sys.argv[3])})\n"
        "perf, missed = time.perf_counter, []\n"
        "t0 = perf()\n"
        "for k in range(1, n + 1):\n"
        "    due = t0 + k * 0.002\n"
        "    while perf() < due:\n"
        "        if busy:\n"
        "            os.sched_yield()\n"
        "        elif due - perf() > 0.0004:\n"
        "            time.sleep(due - perf() - 0.0003)\n"
        "    if perf() - due > 0.002:\n"
        "        missed.append(due - t0)\n"
        "print(' '.join(repr(x) for x in missed))\n"
    )
    pin = [] if cpu is None else [str(cpu)]
    procs = [subprocess.Popen([sys.executable, "-c", code, "1" if busy else "0", repr(duration), *pin],
                              stdout=subprocess.PIPE, text=True) for _ in range(pairs)]
    times = [[float(x) for x in p.communicate()[0].split()] for p in procs]
    return [(len(ts), stalls_of(ts)) for ts in times]


#: the peer of `exchange_floor`: sleeps in recv(), stamps each datagram's lateness on arrival
#: against the deadline the sender put in it (perf_counter is CLOCK_MONOTONIC: one clock for both
#: processes), answers it, and prints the latenesses [s] when the sender says stop
_FLOOR_PEER = (
    "import socket, struct, sys, time\n"
    "s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(('127.0.0.1', 0))\n"
    "print(s.getsockname()[1], flush=True)\n"
    "perf, late = time.perf_counter, []\n"
    "while True:\n"
    "    data, addr = s.recvfrom(64)\n"
    "    now = perf()\n"
    "    due, = struct.unpack('<d', data)\n"
    "    if due < 0.0:\n"
    "        break\n"
    "    late.append(now - due)\n"
    "    s.sendto(data, addr)\n"
    "print(' '.join(repr(x) for x in late))\n"
)


def exchange_floor(duration: float) -> list[float]:
    """The default mode's floor: two processes with no work exchanging one datagram per 2 ms
    deadline over loopback, each sleeping as coax-sim and coax-autopilot do by default (the sender
    to the deadline, the peer in recv); the peer's lateness [s] at each arrival. An exchange of
    the real SITL has these two wake-ups and its work besides, so its p99 cannot beat this one's."""
    import socket
    import struct

    peer = subprocess.Popen([sys.executable, "-c", _FLOOR_PEER], stdout=subprocess.PIPE, text=True)
    try:
        port = int(peer.stdout.readline())  # type: ignore[union-attr]
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.settimeout(1.0)
        perf = time.perf_counter
        t0 = perf()
        for k in range(1, int(duration * 500) + 1):
            due = t0 + k * 0.002
            while due - perf() > 0.0004:
                time.sleep(due - perf() - 0.0003)
            while perf() < due:
                pass
            sock.sendto(struct.pack("<d", due), ("127.0.0.1", port))
            try:
                sock.recv(64)
            except TimeoutError:
                pass
        sock.sendto(struct.pack("<d", -1.0), ("127.0.0.1", port))
        out = peer.communicate(timeout=30)[0].split("\n")[-2]
        return [float(x) for x in out.split()]
    finally:
        if peer.poll() is None:
            peer.kill()


def floor_text(late: list[float], seconds: float) -> str:
    ms = [x * 1e3 for x in late]
    missed = sum(1 for x in late if x > 0.002)
    return (f"p50 {pct(ms, 50):.3f} ms, p99 {pct(ms, 99):.3f} ms, max {max(ms):.3f} ms, "
            f"{missed} late by > 2 ms ({per_minute(missed, seconds):.1f}/min)")


def pct(xs: list[float], p: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(round(p / 100.0 * (len(s) - 1))))]


#: a SCHED_FIFO busy loop on one core, `stall` s long, once a second from `lead` s on until
#: `until` s: from the guest it looks like a host stall of known length; prints how many it made
_INJECTOR = (
    "import os, sys, time\n"
    "cpu, stall, lead, until = int(sys.argv[1]), *map(float, sys.argv[2:5])\n"
    "os.sched_setaffinity(0, {cpu})\n"
    "try:\n"
    "    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50))\n"
    "except PermissionError:\n"
    "    print(-1); sys.exit(0)\n"
    "t0 = time.monotonic(); n = 0\n"
    "time.sleep(lead)\n"
    "while time.monotonic() - t0 < until:\n"
    "    t = time.monotonic()\n"
    "    while time.monotonic() - t < stall:\n"
    "        pass\n"
    "    n += 1\n"
    "    time.sleep(1.0)\n"
    "print(n)\n"
)


def injected_stalls(scen: str, duration: float, stall_s: float, cpu: int, log_dir: str,
                    estimator: str) -> tuple[int, int, int, int] | None:
    """(floor's missed, stalls injected in it, --cpu flight's missed, stalls injected in it):
    the same stall of `stall_s` made on `cpu` once a second during a busy-wait floor and during
    a --cpu flight of `duration` s. What the SITL adds to a stall, apart from how many stalls
    the host makes and how long (those are not ours, and too heavy-tailed to compare in
    minutes). None without SCHED_FIFO (root or CAP_SYS_NICE)."""
    def inject(lead: float, until: float) -> subprocess.Popen:
        return subprocess.Popen([sys.executable, "-c", _INJECTOR, str(cpu), repr(stall_s),
                                 repr(lead), repr(until)], stdout=subprocess.PIPE, text=True)

    inj = inject(1.0, duration - 1.0)
    f = deadline_floor(duration, True, cpu=cpu)[0][0]
    nf = int(inj.communicate()[0])
    if nf < 0:
        return None
    inj = inject(3.0, duration)  # the flight's processes start in about 2 s
    two_process(scen, duration, 1.0, log_dir, ("--cpu", str(cpu)), estimator=estimator)
    nm = int(inj.communicate()[0])
    return f, nf, lateness(log_dir)[1], nm


def rate_ratio(m: int, f: int) -> tuple[float, float, float]:
    """Ratio of two Poisson counts m and f taken over equal times, with its 95 % interval
    (exact: given m + f, m is binomial with p = r / (1 + r); Clopper–Pearson on p)."""
    from scipy.stats import beta

    if m + f == 0:
        return math.nan, 0.0, math.inf
    lo = beta.ppf(0.025, m, f + 1) if m else 0.0
    hi = beta.ppf(0.975, m + 1, f) if f else 1.0
    return (m / f if f else math.inf), lo / (1.0 - lo), (hi / (1.0 - hi) if hi < 1.0 else math.inf)


def real_time(args: argparse.Namespace, scen: str, tmp: str) -> None:
    """(c): each case flown right after its machine floor (busy-waiting on the core for `--cpu`,
    sleeping otherwise), in `--rt-rounds` rounds of rt-duration/rounds s each, the order of the
    cases alternated, so that a case and its floor see the same spell of the host (its stalls
    come in bursts and its speed changes within minutes); totals over the rounds."""
    k_rounds = args.rt_rounds
    d = args.rt_duration / k_rounds
    cpu = args.cpu if args.cpu is not None else max(os.sched_getaffinity(0))
    want = set(args.rt_case or ("default", "cpu", "rt"))
    cases: list[tuple[str, tuple[str, ...], str | None]] = []
    if "default" in want:
        cases.append(("default (each process sleeps between exchanges)", (), None))
    if "cpu" in want:
        cases.append((f"--cpu {cpu} (one shared core, busy-waiting)", ("--cpu", str(cpu)), None))
    if args.rt_priority and "rt" in want:
        cases.append((f"--rt-priority {args.rt_priority} (SCHED_FIFO)",
                      ("--rt-priority", str(args.rt_priority)), None))
    cases += [(f"default, {py}'s installed build", (), py) for py in args.rt_python]
    late: list[list[float]] = [[] for _ in cases]
    missed = [0] * len(cases)
    floor = [0] * len(cases)  # the floor measured right before each flight, summed
    stalls, floor_stalls = [0] * len(cases), [0] * len(cases)
    refused = [False] * len(cases)
    exchange: list[float] = []
    for r in range(k_rounds):
        line = []
        order = list(range(len(cases))) if r % 2 == 0 else list(range(len(cases)))[::-1]
        for i in order:
            _, both, python = cases[i]
            if not both and python is None:  # the default mode's own floor: no work, exchanging
                ex = exchange_floor(d)
                exchange += ex
                line.append(f"exchange floor {sum(1 for x in ex if x > 0.002)}")
            # what a loop with no work misses of 2 ms deadlines: busy-waiting on the core, as
            # --cpu does, or sleeping to each, as each process does otherwise
            f, fst = (deadline_floor(d, True, cpu=cpu) if "--cpu" in both
                      else deadline_floor(d, False))[0]
            c = os.path.join(tmp, f"c{r}_{i}")
            log = two_process(scen, d, 1.0, c, both, estimator=args.estimator, python=python)[1]
            refused[i] |= "--rt-priority" in both and "SCHED_FIFO" not in log
            x, m, st = lateness(c)
            late[i] += x
            missed[i] += m
            floor[i] += f
            stalls[i] += st
            floor_stalls[i] += fst
            line.append(f"{python or (both[0] if both else 'default')} p99 "
                        f"{pct(x, 99) * 1e3:.3f} ms, max {max(x) * 1e3:.1f} ms, {m} missed in "
                        f"{st} stalls (floor {f} in {fst})")
        print(f"(c) round {r + 1}/{k_rounds}, {d:g} s each: " + "; ".join(line), flush=True)
    t = args.rt_duration
    if exchange:
        print(f"    exchange floor (default mode), {t:g} s: two processes with no work, one "
              f"datagram per 2 ms deadline, both sleeping: {floor_text(exchange, t)}")
    for i, (how, both, _) in enumerate(cases):
        ms = [x * 1e3 for x in late[i]]
        ratio = rate_ratio(missed[i], floor[i])[0]  # no interval: the ticks come in clusters
        s_ratio, s_lo, s_hi = rate_ratio(stalls[i], floor_stalls[i])
        print(f"(c) real time, {t:g} s in {k_rounds} rounds, on {args.estimator}, {how}"
              f"{' REFUSED' if refused[i] else ''}: lateness ({len(ms)} samples) p50 "
              f"{pct(ms, 50):.3f} ms, p99 {pct(ms, 99):.3f} ms, max {max(ms):.3f} ms; missed "
              f"{missed[i]} = {per_minute(missed[i], t):.1f}/min against the "
              f"{'busy-waiting' if '--cpu' in both else 'sleeping'} floor's {floor[i]} = "
              f"{per_minute(floor[i], t):.1f}/min (ratio {ratio:.2f}); in stalls "
              f"{stalls[i]} against {floor_stalls[i]} (ratio {s_ratio:.2f}, 95 % interval "
              f"{s_lo:.2f}–{s_hi:.2f}) (targets: p99 ≤ 1 ms, ≤ 0.5 ms with --cpu; missed ≤ 1.5× "
              f"the floor with --cpu)", flush=True)
    if args.rt_inject and "cpu" in want:
        got = injected_stalls(scen, d, args.rt_inject * 1e-3, cpu, os.path.join(tmp, "inject"),
                              args.estimator)
        if got is None:
            print("    injected stalls: skipped (SCHED_FIFO refused: needs root or CAP_SYS_NICE)")
        else:
            f, nf, m, nm = got
            print(f"(c) injected stalls of {args.rt_inject:g} ms on cpu {cpu}, one a second, {d:g} s "
                  f"each: the busy-wait floor missed {f} in {nf} ({f / nf:.2f} per stall; "
                  f"⌈(S − 2 ms) / 2 ms⌉ = {math.ceil((args.rt_inject - 2.0) / 2.0 - 1e-9)}), the "
                  f"--cpu flight {m} in {nm} ({m / nm:.2f} per stall): ratio "
                  f"{(m / nm) / (f / nf):.2f}", flush=True)
    two = deadline_floor(d, True, 2)
    print(f"    two busy-waiting loops at once (one per vCPU), {d:g} s: (missed, stalls) {two}")
    if args.two_vehicles:
        cpus = sorted(os.sched_getaffinity(0))
        layouts = [("default", ((), ())),
                   (f"both on --cpu {cpu}", (("--cpu", str(cpu)),) * 2)]
        if len(cpus) > 1:
            layouts.append((f"--cpu {cpus[-2]} and --cpu {cpus[-1]}",
                            (("--cpu", str(cpus[-2])), ("--cpu", str(cpus[-1])))))
        for k, (how, opts) in enumerate(layouts):
            lines = two_vehicles(scen, t, os.path.join(tmp, f"v{k}"), opts)
            for i, line in enumerate(lines):
                print(f"(c) two vehicles at once, {how}, vehicle {i + 1}: {line}", flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated s per (a)/(b) run")
    ap.add_argument("--rt-duration", type=float, default=60.0,
                    help="simulated s of each case of (c), and of each floor")
    ap.add_argument("--rt-rounds", type=int, default=3,
                    help="(c) alternates its cases and floors in this many rounds")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--skip-rt", action="store_true", help="skip (c)")
    ap.add_argument("--skip-ab", action="store_true", help="run (c) only")
    ap.add_argument("--rt-priority", type=int, default=10,
                    help="also run (c) with this SCHED_FIFO priority (0 = skip that case)")
    ap.add_argument("--python", action="append", default=[], metavar="PATH",
                    help="also run (a) under this interpreter, interleaved (repeatable)")
    ap.add_argument("--installed", action="append", default=[], metavar="PYTHON",
                    help="also run (a) under this interpreter's installed build (from a scratch "
                         "directory, nothing on its path), interleaved (repeatable)")
    ap.add_argument("--tree", action="append", default=[], metavar="DIR",
                    help="also run (a) and (b) from this source tree, interleaved (repeatable)")
    ap.add_argument("--two-vehicles", action="store_true",
                    help="(c) also with two SITL instances flying at once (default, both on one "
                         "core, one per core)")
    ap.add_argument("--estimator", choices=tuple(ESTIMATORS), default="truth",
                    help="(c) flies on the full state (default, as (a) and (b)) or on the EKF "
                         "with the rtk sensors (coax-sitl's default)")
    ap.add_argument("--rt-case", action="append", choices=("default", "cpu", "rt"),
                    help="(c) flies only these cases (repeatable; default: all three)")
    ap.add_argument("--rt-python", action="append", default=[], metavar="PYTHON",
                    help="(c) also flies its default case under this interpreter's installed "
                         "build, in the same rounds (repeatable)")
    ap.add_argument("--rt-inject", type=float, default=0.0, metavar="MS",
                    help="(c) also makes stalls of MS ms on the --cpu core (a SCHED_FIFO busy "
                         "loop, once a second) in a floor and a --cpu flight: what a stall costs "
                         "each (needs root or CAP_SYS_NICE; default 0 = off)")
    ap.add_argument("--cpu", type=int, default=None,
                    help="the core for the shared-core case of (c) (default: the last usable)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        scen = os.path.join(tmp, "scenario.yaml")
        with open(scen, "w") as fh:
            fh.write(SCENARIO)
        if args.skip_ab:
            real_time(args, scen, tmp)
            return 0
        a_runs, b_runs = [], []
        other: dict[str, list[float]] = {py: [] for py in args.python}
        installed: dict[str, list[float]] = {py: [] for py in args.installed}
        trees: dict[str, tuple[list[float], list[float]]] = {t: ([], []) for t in args.tree}
        for k in range(args.runs):  # interleaved, so both see the same machine load
            a_runs.append(one_process_under(sys.executable, scen, args.duration) if trees
                          else one_process(scen, args.duration))  # a child, as the trees' runs
            b_runs.append(two_process(scen, args.duration, 0.0, os.path.join(tmp, f"b{k}"),
                                      tree=ROOT if trees else None)[0])
            for py, runs in other.items():
                runs.append(one_process_under(py, scen, args.duration))
            for py, runs in installed.items():
                runs.append(one_process_installed(py, scen, args.duration))
            for tree, (ta, tb) in trees.items():
                ta.append(one_process_under(sys.executable, scen, args.duration, tree))
                tb.append(two_process(scen, args.duration, 0.0, os.path.join(tmp, f"t{k}"),
                                      tree=tree)[0])
            extra = "".join(f"  (a) {py}: {runs[-1]:.2f}×" for py, runs in other.items())
            extra += "".join(f"  (a) installed {py}: {runs[-1]:.2f}×" for py, runs in installed.items())
            extra += "".join(f"  {t}: (a) {ta[-1]:.2f}× (b) {tb[-1]:.2f}×"
                             for t, (ta, tb) in trees.items())
            print(f"run {k + 1}: (a) {a_runs[-1]:.2f}×  (b) {b_runs[-1]:.2f}×{extra}", flush=True)
        a, b = statistics.median(a_runs), statistics.median(b_runs)
        print(f"(a) one process:             {a:6.2f} simulated s per wall s (median of {args.runs}, "
              f"runs {min(a_runs):.2f}–{max(a_runs):.2f}; target ≥ 25)")
        print(f"(b) two processes, UDP lock: {b:6.2f} simulated s per wall s (median of {args.runs}, "
              f"runs {min(b_runs):.2f}–{max(b_runs):.2f}; target ≥ 12)")
        print(f"    ratio (a)/(b): {a / b:.2f}")
        for py, runs in other.items():
            o = statistics.median(runs)
            print(f"(a) under {py}: {o:6.2f} (runs {min(runs):.2f}–{max(runs):.2f}); "
                  f"ratio to {sys.executable}: {o / a:.2f}")
        for py, runs in installed.items():
            o = statistics.median(runs)
            print(f"(a) installed under {py}: {o:6.2f} (runs {min(runs):.2f}–{max(runs):.2f}); "
                  f"this build's ratio to it: {a / o:.2f} (per run: "
                  + ", ".join(f"{x / y:.2f}" for x, y in zip(a_runs, runs, strict=True)) + ")")
        for tree, (ta, tb) in trees.items():
            ma, mb = statistics.median(ta), statistics.median(tb)
            print(f"tree {tree}: (a) {ma:6.2f}, (b) {mb:6.2f}; this tree's ratio to it: "
                  f"(a) {a / ma:.3f}, (b) {b / mb:.3f}")
        ours, pym = codec_us()
        print(f"    link encoding per exchange (4 frames out and in): {ours:.1f} µs with this codec, "
              f"{pym:.1f} µs with pymavlink objects + parser (ratio {pym / ours:.2f})")
        if not args.skip_rt:
            real_time(args, scen, tmp)
    return 0


if __name__ == "__main__":
    sys.exit(main())
