"""`coax-sitl demo`: the one-command demonstration.

Starts ``coax-sim`` and ``coax-autopilot`` (as ``coax-sitl`` does, as fast as the machine allows
by default), then flies the built-in mission (`gcs_tools/data/demo_mission.yaml`: take-off, a
3 m square, land) through the same client code as ``coax-gcs fly`` (`gcs_tools.flights.fly_mission`).
When the first corner begins it switches the paper's disturbance profiles on in the simulator
(the ``coax-gcs disturb paper`` path: COMMAND_LONG to the simulator component, see
`vehicle_sim.injection`), shows progress, prints the summary table and writes the paper-style
figures of the flight log (`gcs_tools.plots.plot_flight_log`).

It talks to the vehicle on its GCS link port (udpout 127.0.0.1:18570 + N; the vehicle answers
whoever speaks), so a QGroundControl listening on 14550 can watch the same flight.
Everything it writes goes under ``--out`` (default ``./coax-demo``): ``logs/`` (the flight's .ulg
and .tlog), ``state/`` (the autopilot's parameter and mission files, fresh for each run), ``plots/``.
"""

from __future__ import annotations

import argparse
import glob
import os
import shutil
import sys
import time
from importlib import resources

from gcs_tools import missionfiles
from gcs_tools.client import CommandError, GcsError, SimComponent, VehicleClient
from gcs_tools.flights import FlightError, fly_mission
from simlink.ports import endpoints
from sitl_tools.launcher import Launcher, add_start_arguments, check_ports
from vehicle_sim import injection as inj

PAPER_F = (1.0, -1.0, -1.0)  # F̄ext amplitudes (docs/model.md#disturbances; z up) in NED signs
PAPER_G = (0.3, -0.3, -0.5)  # Γ̄ext amplitudes in FRD signs


class DemoError(RuntimeError):
    """A demo failure to report as one line."""


def demo_mission_path() -> str:
    return str(resources.files("gcs_tools").joinpath("data", "demo_mission.yaml"))


def add_demo_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--speed", type=float, default=0.0,
                   help="simulation speed: 0 = as fast as possible (default), 1 = real time")
    p.add_argument("--instance", type=int, default=0, help="SITL instance N (ports + N)")
    p.add_argument("--controller", default="ftdo", help="controller (default ftdo)")
    p.add_argument("--mission", default=None, help="mission file instead of the built-in one")
    p.add_argument("--disturb-at", type=int, default=2,
                   help="mission item at which the paper's disturbances start (default 2; -1 = never)")
    p.add_argument("--out", default="./coax-demo", help="output directory (default ./coax-demo)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--timeout", type=float, default=300.0, help="wall seconds for the flight")
    p.add_argument("--log-level", default="WARNING", help="the children's log level")


def run_demo(a: argparse.Namespace) -> int:
    mission_path = a.mission or demo_mission_path()
    try:
        ep = endpoints(a.instance)
        if not a.speed >= 0:
            raise DemoError(f"--speed must be ≥ 0, got {a.speed}")
        mf = missionfiles.load(mission_path)
    except (ValueError, DemoError) as e:
        print(f"coax-sitl demo: error: {e}", file=sys.stderr)
        return 2
    busy = check_ports(ep)
    if busy:
        print(busy, file=sys.stderr)
        return 2
    out = os.path.abspath(a.out)
    log_dir, state_dir, plot_dir = (os.path.join(out, d) for d in ("logs", "state", "plots"))
    shutil.rmtree(state_dir, ignore_errors=True)  # a fresh vehicle: no saved mission or params
    os.makedirs(log_dir, exist_ok=True)
    sp = argparse.ArgumentParser()
    add_start_arguments(sp)  # coax-sitl's own defaults for everything the demo does not set
    sitl_args = sp.parse_args(["--speed", repr(a.speed), "--instance", str(a.instance),
                               "--controller", a.controller, "--log-dir", log_dir,
                               "--log-level", a.log_level, "--state-dir", state_dir])
    la = Launcher(sitl_args, ep)
    t_wall = time.monotonic()
    print(f"coax-sitl demo: starting simulator and autopilot (instance {a.instance}, "
          f"speed {'max' if a.speed == 0 else a.speed})", flush=True)
    la.start()
    client = sim = None
    try:
        client = VehicleClient(f"udpout:127.0.0.1:{ep.gcs_local}", ep.sysid, timeout=30.0)
        client.connect()
        client.snapshot(3.0)
        print(f"coax-sitl demo: connected to system {ep.sysid}; flying {mission_path} "
              f"({len(mf.items)} items)", flush=True)
        sim = SimComponent("127.0.0.1", ep.sim_port, ep.sysid)
        switched = []

        def on_item(seq: int) -> None:
            if seq == a.disturb_at and not switched:
                switched.append(seq)
                for kind, amp in ((inj.PAPER_FORCE, PAPER_F), (inj.PAPER_MOMENT, PAPER_G)):
                    text = sim.disturb(kind, *amp)
                    print(f"\ncoax-sitl demo: disturbance on at item {seq}: {text}", flush=True)

        def dead() -> str | None:
            for name, p in la.children:
                if p.poll() is not None:
                    return f"{name} exited (code {p.returncode})"
            return None

        summ = fly_mission(client, mf, on_item=on_item, flight_timeout=a.timeout)
        why = dead()
        if why:
            raise DemoError(why)
        print(summ.table(), flush=True)
        if not a.no_plots:
            time.sleep(0.6)  # the flight log is flushed every 0.5 s
            logs = sorted(glob.glob(os.path.join(log_dir, "*.ulg")), key=os.path.getmtime)
            if not logs:
                raise DemoError(f"no flight log in {log_dir}")
            from gcs_tools.plots import plot_flight_log

            for path in plot_flight_log(logs[-1], plot_dir):
                print(f"coax-sitl demo: figure {path}")
            print(f"coax-sitl demo: flight log {logs[-1]}")
        print(f"coax-sitl demo: done in {time.monotonic() - t_wall:.1f} s wall", flush=True)
        return 0
    except (GcsError, CommandError, FlightError, DemoError) as e:
        why = None
        for name, p in la.children:
            if p.poll() is not None:
                why = f" ({name} exited with code {p.returncode})"
        print(f"\ncoax-sitl demo: error: {e}{why or ''}", file=sys.stderr)
        return 1
    finally:
        if sim is not None:
            sim.close()
        if client is not None:
            client.close()
        la.stop_all()
