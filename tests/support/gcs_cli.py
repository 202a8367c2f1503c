"""coax-gcs as a process against a `coax-sitl` launcher: the CLI runner and the module fixture's
body (a SITL on a free instance with a connected observer), shared by the SITL tests of coax-gcs."""

from __future__ import annotations

import json
import socket
import subprocess

from gcs_tools.client import VehicleClient
from sitl_tools.launcher import DEFAULT_HOME
from support.sitl_support import PY, Proc, gcs_port_args, sitl_endpoints
from vehicle_sim.sim_config import load_config

HOME = tuple(float(v) for v in DEFAULT_HOME.split(","))
MASS = load_config({}).vehicle.body.mass
SPEED = 4  # × real time: fast, and predictable on a loaded machine
RCVBUF = 4 * 1024 * 1024  # the observer's receive buffer, bytes (capped at net.core.rmem_max)


class Gcs:
    def __init__(self, instance: int, cwd: str) -> None:
        self.instance = instance
        self.cwd = cwd

    def run(self, *args: str, timeout: float = 120.0, ok: bool = True) -> subprocess.CompletedProcess:
        cp = subprocess.run([PY, "-m", "gcs_tools.cli", "--instance", str(self.instance), *args],
                            capture_output=True, text=True, timeout=timeout, cwd=self.cwd)
        if ok:
            assert cp.returncode == 0, f"coax-gcs {' '.join(args)}: rc {cp.returncode}\n" \
                                       f"{cp.stdout}\n{cp.stderr}"
        return cp

    def json(self, *args: str, **kw) -> dict:
        return json.loads(self.run(*args, "--json", **kw).stdout)

    def fails(self, *args: str, needle: str) -> str:
        cp = self.run(*args, ok=False)
        assert cp.returncode == 1, (cp.returncode, cp.stdout, cp.stderr)
        lines = cp.stderr.strip().splitlines()
        assert len(lines) == 1, cp.stderr  # one clear line
        assert lines[0].startswith("coax-gcs: error: ") and needle in lines[0], lines[0]
        return lines[0]


def sitl_with_observer(d, n: int, extra: tuple[str, ...] = (), speed: float = SPEED):
    """`coax-sitl` at `speed` (default SPEED) on instance n in directory d (its defaults: the EKF on the rtk
    sensors, unless `extra` options say otherwise), with a connected observer that has waited
    for the vehicle to be ready to arm (the estimator aligned) as a ground station does: yields
    (Gcs, d, the launcher); stops the launcher afterwards (the body of the module fixtures)."""
    p = Proc(["-m", "sitl_tools.sitl", "--instance", str(n), *gcs_port_args(n), "--speed", str(speed),
              "--log-level", "WARNING", "--log-dir", str(d / "logs"), *extra], str(d / "sitl.log"),
             cwd=str(d))
    g = Gcs(n, str(d))
    # an observer beside the CLI, for waiting on the flight without a process per poll: it
    # speaks to the vehicle's GCS link port (the vehicle answers whoever speaks)
    g.obs = VehicleClient(f"udpout:127.0.0.1:{sitl_endpoints(n).gcs_local}", sitl_endpoints(n).sysid)
    # the observer is not read while a CLI process runs: a buffer large enough for that pause
    # keeps a STATUSTEXT the test waits for from being dropped on a loaded machine
    sock = getattr(g.obs.conn, "port", None)
    if sock is not None:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF)
    try:
        g.obs.connect(60.0)
        g.obs.wait_ready_to_arm(60.0)
        g.obs.snapshot(5.0)
        yield g, d, p
    finally:
        g.obs.close()
        p.signal(15)
        try:
            p.wait(10)
        finally:
            p.kill()
