"""Helpers for the SITL tests: real subprocesses on 127.0.0.1, ports chosen by `--instance`.

Every instance's GCS link sends to 14550 (PX4's map, docs/mavlink.md#links-and-ports): tests running side
by side would hear each other there, so a test's SITL sends its GCS link to a port of its own,
``TEST_GCS_PORT + N`` (`gcs_port_args`, `sitl_endpoints`)."""

from __future__ import annotations

import atexit
import csv
import glob
import os
import signal
import socket
import struct
import subprocess
import sys
import time
from collections.abc import Callable
from typing import Any

from autopilot.loop import WALL_COLUMNS
from gcs_tools.flight_csv import open_flight_csv
from simlink.ports import Endpoints, endpoints

from pymavlink.dialects.v20 import development as M  # isort: skip

PY = sys.executable
WALL = WALL_COLUMNS  # wall-clock columns: differ between runs of one flight


#: a test SITL's GCS link sends to TEST_GCS_PORT + N, its API link to TEST_API_PORT + N (outside
#: PX4's map: from instance 10 on PX4's API links all go to 14549, so two test files flying side
#: by side would hear each other's vehicles there and find no instance whose 14549 is free)
TEST_GCS_PORT = 24550
TEST_API_PORT = 34540


def sitl_endpoints(instance: int) -> Endpoints:
    """Instance N's ports as a test starts it (`gcs_port_args`)."""
    return endpoints(instance, gcs_port=TEST_GCS_PORT + instance, api_port=TEST_API_PORT + instance)


def gcs_port_args(instance: int) -> list[str]:
    """The options that send a test SITL's GCS and API links to ports of its own (coax-sitl,
    coax-autopilot)."""
    return ["--gcs-port", str(TEST_GCS_PORT + instance), "--api-port", str(TEST_API_PORT + instance)]


def ports_free(instance: int) -> bool:
    ep = sitl_endpoints(instance)
    for port in (ep.sim_port, ep.gcs_local, ep.api_local, ep.gcs_remote, ep.api_remote):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.bind(("0.0.0.0", port))
        except OSError:
            return False
        finally:
            s.close()
    return True


def pick_instance(start: int) -> int:
    """The first instance ≥ start whose ports are all free (tests of other files may run)."""
    for n in range(start, start + 15):
        if ports_free(n):
            return n
    raise RuntimeError(f"no free SITL instance in {start}..{start + 14}")


class Proc:
    """A child process with its stderr in a file (read while it runs) and certain cleanup.

    Certain: a start that fails (`wait_text` timing out before the caller holds the process in
    its try/finally) stops it, and the worker stops any still running when it exits. Why: a
    SITL whose start timed out under load once kept flying at --speed 2 to the end of the run,
    four of them, each a fifth of a core, loading every test after them."""

    running: set[Proc] = set()  # started and not yet killed (`kill`)

    def __init__(self, args: list[str], log_path: str, cwd: str | None = None) -> None:
        self.log_path = log_path
        self._fh = open(log_path, "wb")
        self.p = subprocess.Popen([PY, *args], stdout=self._fh, stderr=subprocess.STDOUT, cwd=cwd,
                                  env={**os.environ, "PYTHONUNBUFFERED": "1"})
        Proc.running.add(self)

    @property
    def pid(self) -> int:
        return self.p.pid

    def text(self) -> str:
        with open(self.log_path, encoding="utf-8", errors="replace") as fh:
            return fh.read()

    def wait_text(self, needle: str, timeout: float = 30.0) -> str:
        try:
            wait_for(lambda: needle in self.text(), timeout, f"{needle!r} in {self.log_path}")
        except AssertionError:
            stop_all(self)  # the caller may not hold it yet: no process outlives its test
            raise
        return self.text()

    def wait(self, timeout: float = 60.0) -> int:
        try:
            return self.p.wait(timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            raise AssertionError(f"process did not exit in {timeout} s; log:\n{self.text()[-3000:]}") from None

    def kill(self) -> None:
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait()
        self._fh.close()
        Proc.running.discard(self)

    def signal(self, sig: int) -> None:
        self.p.send_signal(sig)


def wait_for(pred: Callable[[], bool], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.02)


def mavsdk_system(sdk: object, sysid: int, timeout: float = 15.0) -> object:
    """Native MAVSDK's System for our vehicle's `sysid`, not whichever autopilot speaks first.

    From instance 10 on every API link goes to 14549 (PX4's map, docs/mavlink.md#links-and-ports),
    so other SITLs on the machine may be heard on the same port: `first_autopilot` took them."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for s in sdk.get_systems():  # type: ignore[attr-defined]
            if s.get_system_id() == sysid and s.has_autopilot():
                return s
        time.sleep(0.1)
    seen = [s.get_system_id() for s in sdk.get_systems()]  # type: ignore[attr-defined]
    raise AssertionError(f"MAVSDK found no autopilot with system id {sysid} in {timeout} s (saw {seen})")


def pid_alive(pid: int) -> bool:
    """True if `pid` exists and is not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def read_csv(path: str) -> tuple[list[str], list[list[str]]]:
    """A flight CSV's header and rows; a `.csv.gz` (`--csv-gz`) decompressed."""
    with open_flight_csv(path) as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def flight_csvs(log_dir: str) -> list[str]:
    return sorted(glob.glob(os.path.join(log_dir, "*.csv")), key=os.path.getmtime)


def column(header: list[str], rows: list[list[str]], name: str) -> list[float]:
    i = header.index(name)
    return [float(r[i]) for r in rows]


def without_wall(header: list[str], rows: list[list[str]]) -> list[tuple[str, ...]]:
    keep = [i for i, h in enumerate(header) if h not in WALL]
    return [tuple(r[i] for i in keep) for r in rows]


@atexit.register
def _stop_the_rest() -> None:
    """At the worker's exit: what a test left running (a SIGTERM lets coax-sitl stop its own
    children; then SIGKILL)."""
    stop_all(*list(Proc.running))


def stop_all(*procs: Proc) -> None:
    for pr in procs:
        if pr.p.poll() is None:
            pr.signal(signal.SIGTERM)
    for pr in procs:
        try:
            pr.p.wait(5)
        except subprocess.TimeoutExpired:
            pass
        pr.kill()


def set_int_as_mavsdk(c: Any, name: str, value: int) -> tuple[int, int]:
    """(`c`: a gcs_tools VehicleClient) PARAM_SET as MAVSDK's set_param_int: MAV_PARAM_TYPE_INT32, the int's bytes in the float;
    returns the answering PARAM_VALUE's (type, value decoded bytewise)."""
    f = struct.unpack("<f", struct.pack("<i", value))[0]
    c.send(M.MAVLink_param_set_message(c.target[0], c.target[1], name.encode(), f,
                                       M.MAV_PARAM_TYPE_INT32))
    end = time.monotonic() + 3
    while time.monotonic() < end:
        for m in c.pump(0.05):
            if m.get_type() == "PARAM_VALUE" and m.param_id == name:
                return m.param_type, struct.unpack("<i", struct.pack("<f", m.param_value))[0]
    raise AssertionError(f"no PARAM_VALUE {name}")
