"""`coax-sitl --count 3`: three vehicles on PX4's port map, real processes and UDP. One listener
on the shared ground-station port sees every system id (each from its own 18570 + N), a
command addressed to one vehicle changes that vehicle only (sent to all three), each takes
off with `coax-gcs --instance K` to an altitude of its own, `coax-gcs relay --instance K`
reaches vehicle K, each writes its own log, and one Ctrl-C stops all six processes."""

from __future__ import annotations

import glob
import json
import re
import signal
import socket
import subprocess
import time

from pymavlink import mavutil
from support.sitl_support import (
    PY,
    TEST_API_PORT,
    TEST_GCS_PORT,
    Proc,
    pid_alive,
    ports_free,
    wait_for,
)

from gcs_tools.client import VehicleClient
from simlink.ports import endpoints

COUNT = 3
PARAM = "MPC_XY_VEL_MAX"


def _free_fleet(start: int) -> int:
    for n in range(start, start + 20):
        if all(ports_free(n + k) for k in range(COUNT)):
            return n
    raise RuntimeError(f"no {COUNT} free SITL instances from {start}")


def _gcs(n: int, *args: str, cwd: str) -> subprocess.Popen:
    return subprocess.Popen([PY, "-m", "gcs_tools.cli", "--instance", str(n), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd)


def _done(p: subprocess.Popen, timeout: float = 150.0) -> str:
    out, err = p.communicate(timeout=timeout)
    assert p.returncode == 0, f"{p.args}: rc {p.returncode}\n{out}\n{err}"
    return out


class GroundStation:
    """A QGroundControl-like listener on one UDP port: every datagram parsed with its sender."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.5)
        self.mav = mavutil.mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        self.mav.robust_parsing = True

    def recv(self, type_: str) -> list:
        try:
            data, a = self.sock.recvfrom(65535)
        except TimeoutError:
            return []
        return [(m, a) for m in (self.mav.parse_buffer(data) or []) if m.get_type() == type_]

    def drain(self) -> None:
        """Drop what queued while nobody read (the take-offs): the socket's backlog is older
        than the flights it is read for."""
        self.sock.setblocking(False)
        try:
            while True:
                self.sock.recvfrom(65535)
        except BlockingIOError:
            pass
        finally:
            self.sock.settimeout(0.5)

    def send(self, msg, a: tuple[str, int]) -> None:
        self.sock.sendto(msg.pack(self.mav), a)

    def close(self) -> None:
        self.sock.close()


def _param_set_msg(mav, sysid: int, value: float):
    return mav.param_set_encode(sysid, 1, PARAM.encode(), value,
                                mavutil.mavlink.MAV_PARAM_TYPE_REAL32)


def test_three_vehicles_one_ground_station_no_cross_talk(tmp_path):
    n = _free_fleet(140)
    gcs_port = TEST_GCS_PORT + n  # every vehicle's GCS link sends here (14550 outside tests)
    sysids = [endpoints(n + k).sysid for k in range(COUNT)]
    d = str(tmp_path)
    la = Proc(["-m", "sitl_tools.sitl", "--count", str(COUNT), "--spacing", "3", "--instance",
               str(n), "--gcs-port", str(gcs_port), "--api-port", str(TEST_API_PORT + n),
               "--speed", "2", "--log-level", "WARNING",
               "--log-dir", str(tmp_path / "logs")], str(tmp_path / "sitl.log"), cwd=d)
    gs = GroundStation(gcs_port)
    try:
        pids = [int(x) for x in re.findall(r"=(\d+)", la.wait_text("coax-sitl: pids", 30)
                                           .split("coax-sitl: pids")[1].splitlines()[0])]
        assert len(pids) == 2 * COUNT

        # one ground station on the shared port: every vehicle, each from its own bound port
        addr: dict[int, tuple[str, int]] = {}
        end = time.monotonic() + 60
        while len(addr) < COUNT and time.monotonic() < end:
            for m, a in gs.recv("HEARTBEAT"):
                if m.get_srcComponent() == 1:
                    addr[m.get_srcSystem()] = a
        assert sorted(addr) == sysids
        assert {s: addr[s][1] for s in sysids} == {
            endpoints(n + k).sysid: endpoints(n + k).gcs_local for k in range(COUNT)}

        # no cross-talk: a PARAM_SET for vehicle k, sent to all three, changes vehicle k only
        values = {s: 3.0 + 0.25 * k for k, s in enumerate(sysids)}
        for s, v in values.items():
            for a in addr.values():
                gs.send(_param_set_msg(gs.mav, s, v), a)
            time.sleep(0.3)
        for k, s in enumerate(sysids):
            got = json.loads(_done(_gcs(n + k, "param", "get", PARAM, "--json", cwd=d)))[PARAM]
            assert abs(got - values[s]) < 1e-6, (s, got, values)

        # each takes QGroundControl's take-off (arm, NAV_TAKEOFF) to its own altitude, together
        alts = {s: 1.5 + k for k, s in enumerate(sysids)}
        procs = [_gcs(n + k, "takeoff", str(alts[s]), "--wait", "--wait-timeout", "120", cwd=d)
                 for k, s in enumerate(sysids)]
        for p in procs:
            assert "airborne" in _done(p)
        rel: dict[int, float] = {}
        lon: dict[int, float] = {}
        gs.drain()
        end = time.monotonic() + 10
        while len(rel) < COUNT and time.monotonic() < end:
            for m, _a in gs.recv("GLOBAL_POSITION_INT"):
                rel[m.get_srcSystem()] = m.relative_alt * 1e-3
                lon[m.get_srcSystem()] = m.lon * 1e-7
        print("fleet: altitudes above home", {s: round(v, 2) for s, v in rel.items()})
        for s in sysids:
            assert abs(rel[s] - alts[s]) < 0.3, (s, rel, alts)
        assert lon[sysids[0]] < lon[sysids[1]] < lon[sysids[2]]  # placed 3 m apart, east

        # `coax-gcs relay --instance K` targets vehicle K's GCS link
        k = 1
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", 0))
        rport = sock.getsockname()[1]
        sock.close()
        relay = subprocess.Popen([PY, "-m", "gcs_tools.cli", "relay", "--instance", str(n + k),
                                  "--listen", f"127.0.0.1:{rport}", "--loss", "0",
                                  "--stats-every", "0"], stdout=subprocess.PIPE, text=True)
        try:
            assert f"<-> 127.0.0.1:{endpoints(n + k).gcs_local}" in relay.stdout.readline()
            with VehicleClient(f"udpout:127.0.0.1:{rport}", sysids[k], timeout=10) as c:
                c.connect(10)
                assert abs(c.param_get(PARAM) - values[sysids[k]]) < 1e-6
        finally:
            relay.terminate()
            relay.wait(10)

        # one Ctrl-C stops every vehicle
        la.signal(signal.SIGINT)
        assert la.wait(20) == 0
        wait_for(lambda: not any(pid_alive(p) for p in pids), 10, "every child to exit")
        for s in sysids:
            assert glob.glob(str(tmp_path / "logs" / f"*_sys{s}_*.ulg")), s
    finally:
        gs.close()
        la.kill()
