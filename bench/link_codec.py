"""Benchmark: the simulator-link codec, call by call, on the installed build and the pure source.

Times each half of an exchange's encoding (µs per call, median of `--repeat` timings of
`--number` calls): the simulator's `MeasurementEncoder.encode` (with the sensor suite and the
battery, as `SimLinkCore.measurement` calls it: HIL_SENSOR + ODOMETRY every exchange, a
BATTERY_STATUS every 50th), the autopilot's `MeasurementDecoder.decode` into its `SensorInput`
(datagrams recorded from a real lockstep flight: GPS fixes, mag / baro updates, battery),
`split_frames` (the decoders' frame walk, CRCs checked; `iter_frames` on a build without it)
on those datagrams, and both ends of HIL_ACTUATOR_CONTROLS.

`--compare` runs this script as a child on the installed build and on the source tree as pure
Python (PYTHONPATH=<repo>), alternately, `--rounds` times, plus once per round under each
`--python` interpreter (another venv's installed build, e.g. a reference commit's) and each
`--tree` (another checkout, as pure Python), and prints
each case's median with the ratios to the installed build measured in the same run.

`--instructions` counts instead of timing: each case runs under valgrind's callgrind (a dump at
each case's end) and prints CPU instructions per call, which do not depend on the machine's load
(the same figure on every run); with `--compare`, for each build and interpreter as above.

Run: `python bench/link_codec.py [--compare [--rounds 5] [--python OTHER_VENV/bin/python]]
[--instructions]` from a directory outside the tree (so that the installed build is imported).
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import statistics
import subprocess
import sys
import tempfile
import timeit
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _cases(exchanges: int = 2000) -> dict[str, Callable[[], object]]:
    from autopilot.sensors import SensorInput
    from simlink.actuation import ActuatorDecoder, ActuatorEncoder
    try:
        from simlink.codec import split_frames as walk
    except ImportError:  # a build from before split_frames (e.g. a reference commit's)
        from simlink.codec import iter_frames as walk  # type: ignore[assignment]
    from simlink.measurement import MeasurementDecoder, MeasurementEncoder
    from vehicle_sim.rotor import hover_speeds
    from vehicle_sim.server import SimLinkCore
    from vehicle_sim.sim_config import load_sim_config
    from vehicle_sim.simulator import Simulator

    # a recorded flight: `exchanges` (4 simulated s) hovering on the default scenario's sensors
    sim = Simulator(load_sim_config(None))
    core = SimLinkCore(sim)
    w1, w2 = hover_speeds(sim.cfg.plant)
    grams = [core.measurement(force_state=True)]
    for _ in range(exchanges):
        core.sim.step_held(w1, w2, 0.0, 0.0, True, core.steps)
        core.time_usec = int(round(sim.t * 1e6))
        grams.append(core.measurement())

    # the encoder's inputs: the simulator's own objects, the clock and the state sample advancing
    enc = MeasurementEncoder(1, 488.0)
    meas, imu, battery, aux = sim.measurement, sim.imu, sim.battery, sim.sensor_readout()
    clock = [0]

    def encode() -> object:
        k = clock[0] = clock[0] + 2000
        meas.t = k * 1e-6
        return enc.encode(k, meas, imu.accel, imu.gyro, 3.0, False, battery, aux)

    dec = MeasurementDecoder(SensorInput)
    n = len(grams)
    at = [0]

    def decode() -> object:
        i = at[0] = (at[0] + 1) % n
        return dec.decode(grams[i])

    def frames() -> object:
        i = at[0] = (at[0] + 1) % n
        return walk(grams[i])

    aenc, adec = ActuatorEncoder(1), ActuatorDecoder()
    ctl = aenc.encode(2000, 0.6, 0.7, 0.1, -0.1, True)

    def act_encode() -> object:
        k = clock[0] = clock[0] + 2000
        return aenc.encode(k, 0.6, 0.7, 0.1, -0.1, True)

    return {
        "MeasurementEncoder.encode": encode,
        "MeasurementDecoder.decode (SensorInput)": decode,
        "frame walk (split_frames; before: iter_frames)": frames,
        "ActuatorEncoder.encode": act_encode,
        "ActuatorDecoder.decode": lambda: adec.decode(ctl),
    }


def measure(number: int, repeat: int) -> dict[str, float]:
    """µs per call of each case (median of `repeat` timings)."""
    out = {}
    for name, f in _cases().items():
        ts = timeit.repeat(f, number=number, repeat=repeat)
        out[name] = statistics.median(ts) / number * 1e6
    out["exchange total (the four encode/decode calls)"] = sum(
        v for k, v in out.items() if not k.startswith("frame walk"))
    return out


def _count(n: int) -> None:
    """Under callgrind (`--dump-before=os_getppid`): each case `n` times, then an empty loop of
    the same length, each ended by a dump."""
    cases = _cases(500)
    for f in cases.values():
        for _ in range(50):
            f()  # warm
    os.getppid()
    for f in cases.values():
        for _ in range(n):
            f()
        os.getppid()
        for _ in range(n):
            pass
        os.getppid()
    print(json.dumps(list(cases)))


def _env(source: bool | str) -> dict[str, str]:
    """The installed build (False), this tree as pure Python (True), or another tree (a path)."""
    sys.path.insert(0, str(ROOT / "bench"))
    from build_compare import build_env

    env = build_env(bool(source))
    if isinstance(source, str):
        env["PYTHONPATH"] = source
    return env


def instructions(python: str, source: bool | str, n: int = 200) -> dict[str, float]:
    """Instructions per call of each case (callgrind; the empty loop's subtracted)."""

    with tempfile.TemporaryDirectory() as cwd:
        out = subprocess.run(
            ["valgrind", "--tool=callgrind", "--dump-before=os_getppid",
             f"--callgrind-out-file={cwd}/cg.out", python, str(ROOT / "bench" / "link_codec.py"),
             "--count", str(n)],
            cwd=cwd, env={**_env(source), "PYTHONHASHSEED": "0"}, capture_output=True,
            text=True, check=True).stdout
        totals = []
        for f in sorted(glob.glob(f"{cwd}/cg.out.*"), key=lambda f: int(f.rsplit(".", 1)[1])):
            with open(f) as fh:
                totals.append(next(int(line.split()[1]) for line in fh
                                   if line.startswith(("summary:", "totals:"))))
    names = json.loads(out.splitlines()[-1])
    seg = totals[1:]  # [0]: the start and the warm-up
    res = {name: (seg[2 * k] - seg[2 * k + 1]) / n for k, name in enumerate(names)}
    res["exchange total (the four encode/decode calls)"] = sum(
        v for k, v in res.items() if not k.startswith("frame walk"))
    return res


def _child(python: str, source: bool | str, number: int, repeat: int) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as cwd:  # not the tree: the installed build is imported
        out = subprocess.run(
            [python, str(ROOT / "bench" / "link_codec.py"), "--json", "--number", str(number),
             "--repeat", str(repeat)],
            cwd=cwd, env=_env(source), capture_output=True, text=True, check=True).stdout
    return json.loads(out)


def compare(rounds: int, others: list[str], trees: list[str], number: int, repeat: int,
            count: bool) -> None:
    runs: dict[str, list[dict[str, float]]] = {"installed": [], "pure": []}
    for py in others:
        runs[py] = []
    for tree in trees:
        runs[f"pure {tree}"] = []

    def one(py: str, source: bool | str) -> dict[str, float]:
        return instructions(py, source) if count else _child(py, source, number, repeat)

    for _ in range(1 if count else rounds):  # instruction counts are the same every time
        runs["installed"].append(one(sys.executable, False))
        runs["pure"].append(one(sys.executable, True))
        for py in others:
            runs[py].append(one(py, False))
        for tree in trees:
            runs[f"pure {tree}"].append(one(sys.executable, tree))
    cols = list(runs)
    unit = "CPU instructions per call (callgrind)" if count else (
        f"median of {rounds} alternating rounds, µs per call")
    print(f"{unit}; columns: " + ", ".join(f"[{i}] {c}" for i, c in enumerate(cols)))
    head = "".join(f"{f'[{i}]':>9s}" for i in range(len(cols)))
    ratios = "".join(f"{f'[{i}]/[0]':>9s}" for i in range(1, len(cols)))
    print(f"  {'case':46s}{head}{ratios}")
    for case in runs["installed"][0]:
        med = [statistics.median(r[case] for r in runs[c]) for c in cols]
        print(f"  {case:46s}" + "".join(f"{v:9.0f}" if count else f"{v:9.2f}" for v in med)
              + "".join(f"{v / med[0]:8.2f}×" for v in med[1:]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--number", type=int, default=20000, help="calls per timing")
    ap.add_argument("--repeat", type=int, default=7, help="timings per case (median)")
    ap.add_argument("--compare", action="store_true", help="installed vs pure, alternating")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--python", action="append", default=[],
                    help="another interpreter (venv) to time in each round of --compare")
    ap.add_argument("--tree", action="append", default=[],
                    help="another source tree to run as pure Python in each round of --compare")
    ap.add_argument("--instructions", action="store_true",
                    help="count CPU instructions per call under valgrind instead of timing")
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--count", type=int, default=0, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.count:
        _count(a.count)
        return 0
    if a.compare:
        compare(a.rounds, a.python, a.tree, a.number, a.repeat, a.instructions)
        return 0
    if a.instructions:
        for name, ir in instructions(sys.executable, False).items():
            print(f"  {name:46s} {ir:8.0f} instructions")
        return 0
    res = measure(a.number, a.repeat)
    if a.json:
        print(json.dumps(res))
        return 0
    for name, us in res.items():
        print(f"  {name:46s} {us:8.2f} µs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
