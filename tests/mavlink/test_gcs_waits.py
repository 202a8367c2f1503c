"""`coax-gcs` never hangs (docs/cli.md#coax-gcs-a-scriptable-ground-station): take-off arms a
disarmed vehicle, `--wait` ends at once with the reason when the vehicle disarms or changes mode,
`goto --lat --lon --wait` waits, a command that cannot do what it says exits 1, and commands
survive 20 % loss each way. The CLI runs in-process against the MAVLink services on real UDP."""

from __future__ import annotations

import threading
import time

import pytest
from support.mavlink_harness import Vehicle

from autopilot.geo import GeoOrigin
from gcs_tools.cli import main
from gcs_tools.client import VehicleClient
from gcs_tools.lossy_relay import Impairment, LossyRelay


@pytest.fixture
def vehicle(tmp_path):
    v = Vehicle(tmp_path, [None], pace=1.0)  # real time: a take-off lasts seconds, as flown
    v.start()
    yield v
    v.stop()


def gcs(v: Vehicle, *argv: str) -> int:
    return main(["--connect", f"udpout:127.0.0.1:{v.ports[0]}", "--timeout", "10", *argv])


def _alt(v: Vehicle) -> float:
    return v.sim.pos[2]  # the simulator's world frame is NWU: z up


def test_takeoff_arms_a_disarmed_vehicle_and_waits(vehicle, capsys):
    assert not vehicle.parts.commander.armed
    assert gcs(vehicle, "takeoff", "1.5", "--wait", "--wait-timeout", "60") == 0
    out = capsys.readouterr().out
    assert "armed" in out and "airborne at 1.5" in out
    assert vehicle.parts.commander.armed and abs(_alt(vehicle) - 1.5) < 0.2


def _in_thread(v: Vehicle, *argv: str) -> tuple[threading.Thread, dict]:
    box: dict = {}
    t = threading.Thread(target=lambda: box.setdefault("rc", gcs(v, *argv)), daemon=True)
    t.start()
    return t, box


def _until(pred, timeout: float = 30.0) -> None:
    end = time.monotonic() + timeout
    while not pred():
        assert time.monotonic() < end
        time.sleep(0.02)


def test_takeoff_wait_ends_at_once_when_the_vehicle_disarms(vehicle, capsys):
    cmdr = vehicle.parts.commander
    t, box = _in_thread(vehicle, "takeoff", "3", "--wait", "--wait-timeout", "120")
    _until(lambda: cmdr.armed and _alt(vehicle) > 0.3)
    with vehicle.lock:
        cmdr.disarm(force=True)
    t.join(30)  # far less than --wait-timeout: before, it waited all 120 s
    assert not t.is_alive() and box["rc"] == 1
    err = capsys.readouterr().err
    assert "take-off: the vehicle disarmed" in err and "timed out" not in err


def test_land_wait_ends_at_once_when_the_mode_changes(vehicle, capsys):
    cmdr = vehicle.parts.commander
    assert gcs(vehicle, "takeoff", "2", "--wait", "--wait-timeout", "60") == 0
    t, box = _in_thread(vehicle, "land", "--wait", "--wait-timeout", "120")
    _until(lambda: cmdr.mode.value == "Land" and _alt(vehicle) < 1.8)
    with vehicle.lock:
        cmdr.hold()
    t.join(30)
    assert not t.is_alive() and box["rc"] == 1
    assert "landing: the vehicle switched to Hold" in capsys.readouterr().err


def test_goto_lat_lon_wait_waits_for_arrival(vehicle, capsys):
    assert gcs(vehicle, "takeoff", "2", "--wait", "--wait-timeout", "60") == 0
    lat, lon, _ = GeoOrigin(*vehicle.home).ned_to_global(3.0, -1.0, 0.0)
    assert gcs(vehicle, "goto", "--lat", f"{lat:.8f}", "--lon", f"{lon:.8f}", "--wait",
               "--wait-timeout", "60") == 0  # before: returned at once, vehicle at the start
    assert "arrived" in capsys.readouterr().out
    x, y, _ = vehicle.sim.pos  # NWU: 1 m west is y = +1
    assert abs(x - 3.0) < 0.25 and abs(y - 1.0) < 0.25


def test_commands_that_cannot_act_say_so(vehicle, capsys):
    assert gcs(vehicle, "mission", "start") == 1
    assert "mission start: the vehicle is disarmed" in capsys.readouterr().err
    assert gcs(vehicle, "goto", "--north", "1", "--east", "0", "--wait") == 1
    assert "goto: the vehicle is disarmed" in capsys.readouterr().err
    assert not vehicle.parts.commander.armed


def test_commands_survive_20pct_loss_each_way_and_act_once(tmp_path):
    """200 arm/disarm commands through the seeded lossy relay (20 % each way): none fails, and
    the vehicle arms exactly once per arm command (a retry after a lost ACK is not sent once
    the heartbeat shows the vehicle armed; a repeat the vehicle does get finds it armed)."""
    v = Vehicle(tmp_path, [None], pace=1.0)
    arms: list[str] = []

    class CountingArm:
        """The commander as the action service sees it, its arm counted (a proxy: the compiled
        Commander's methods cannot be replaced)."""

        def __init__(self, commander) -> None:
            self._c = commander

        def __getattr__(self, name: str):
            return getattr(self._c, name)

        def arm(self, force: bool = False):
            r = self._c.arm(force)
            arms.append("again" if r.reason == "already armed" else "armed")
            return r

    v.services.actions.c = CountingArm(v.parts.commander)  # ARM_DISARM calls commander.arm
    relay = LossyRelay(("127.0.0.1", v.ports[0]), Impairment(loss=0.2), seed=5,
                       listen=("127.0.0.1", 0)).start()
    v.start()
    failed = 0
    try:
        with v.lock:
            v.parts.registry.set("COM_DISARM_PRFLT", -1.0)
        with VehicleClient(f"udpout:127.0.0.1:{relay.address[1]}", 1, timeout=10) as c:
            c.connect()
            for i in range(200):
                try:
                    (c.arm if i % 2 == 0 else c.disarm)()
                except Exception:
                    failed += 1
        down = relay.stats["down"]
    finally:
        relay.close()
        v.stop()
    print(f"200 commands: {failed} failed; vehicle armed {arms.count('armed')} times, "
          f"{arms.count('again')} repeats found it armed; relay dropped {down.dropped} of "
          f"{down.received} down")
    assert failed == 0
    assert arms.count("armed") == 100
    assert down.dropped > 0.15 * down.received
