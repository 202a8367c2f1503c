"""MAV_CMD_INJECT_FAILURE the PX4 way: gated by the parameter SYS_FAILURE_EN, carried out by the
simulator.

Why through the simulator: a failure must break the plant or its sensors, not the autopilot's
view of them, so the failsafes meet it as they would a real one. The autopilot sends the
simulator's own "inject failure" command (`simlink.failure_link`, the one `coax-gcs disturb
failure` sends) from a socket of its own to the simulator's port: one mechanism, and the
autopilot never imports the simulator. Nothing here blocks: the command is sent, and the
simulator's answer (its STATUSTEXT) is read back on later polls and said to the ground station.

PX4's semantics (MAVSDK's ``failure.inject(unit, type, instance)``): param1 FAILURE_UNIT, param2
FAILURE_TYPE, param3 instance (0 = all). SYS_FAILURE_EN = 0 (the default) → DENIED with a
STATUSTEXT; a unit or type the simulator cannot break → UNSUPPORTED; a non-integer or negative
value → DENIED. `FAILURE_TYPE_OK` restores the unit. `TABLE` lists what is supported, `EFFECT`
what each does (docs/mavlink.md#failure-injection is generated from both).

The one exception is the MAVLink signal (FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL): the ground-station
link is the autopilot's own, so it is cut here, as PX4's mavlink module does: OFF stops every
ground-station link sending (after the ACK and the STATUSTEXT have left) and stops hearing
everything but MAV_CMD_INJECT_FAILURE (so the heartbeats stop and the GCS-loss failsafe counts as
on a real loss, and a ground station can still send OK, which restores both at once).
"""

from __future__ import annotations

import math
import socket
import time
from collections.abc import Callable

from pymavlink.dialects.v20 import development as mavlink

from autopilot.params import ParamRegistry
from simlink import failure_link as fl

from .commands import CommandArgs, CommandService, Result
from .links import Link, Peer
from .statustext import StatusTextService

M = mavlink
NAN = math.nan
#: how long the simulator may take to answer one send [s], and the sends before giving up
ACK_TIMEOUT_S = 1.0
TRIES = 3
#: GPS "wrong": the position jumps this far north [m] (a receiver reporting a wrong position)
GPS_WRONG_OFFSET_M = 50.0

Send = tuple[float, float, float, float, float, float, float]


def _rotors(instance: int) -> float:
    """Motor instance (PX4: 1-based, 0 = all) → the simulator's rotor (1 upper, 2 lower, 0 both)."""
    if instance not in (0, 1, 2):
        raise ValueError(f"motor instance {instance}: the coaxial has motors 1 (upper) and 2 "
                         "(lower); 0 = both")
    return float(instance)


def _axis(instance: int) -> float:
    """Servo instance (1 = δcx, 2 = δcy, 0 = both) → the simulator's axis."""
    if instance not in (0, 1, 2):
        raise ValueError(f"servo instance {instance}: the swashplate has servos 1 (cx) and 2 "
                         "(cy); 0 = both")
    return float(instance)


def _clear(*types: int) -> list[Send]:
    return [(fl.CLEAR, NAN, float(t), NAN, NAN, NAN, NAN) for t in types]


def _motor_ok(i: int) -> list[Send]:
    _rotors(i)
    return _clear(fl.ROTOR_EFFICIENCY)


def _servo_ok(i: int) -> list[Send]:
    _axis(i)
    return _clear(fl.SERVO_STUCK)


def _one(unit: str, instance: int) -> None:
    if instance not in (0, 1):
        raise ValueError(f"{unit} instance {instance}: the vehicle has one (1; 0 = all)")


def _sensor_fault(sensor: int, mode: int) -> Callable[[int], list[Send]]:
    """The simulator's sensor fault (`vehicle_sim.sensor_faults`) of one sensor and mode."""
    def plan(i: int) -> list[Send]:
        _one(fl.SENSORS[sensor - 1], i)
        return [(fl.SENSOR_FAULT, float(sensor), float(mode), NAN, NAN, NAN, NAN)]
    return plan


def _sensor_ok(sensor: int) -> Callable[[int], list[Send]]:
    def plan(i: int) -> list[Send]:
        _one(fl.SENSORS[sensor - 1], i)
        return [(fl.CLEAR, NAN, float(fl.SENSOR_FAULT), float(sensor), NAN, NAN, NAN)]
    return plan


def _local(i: int) -> list[Send]:
    """Carried out by the autopilot itself (the MAVLink signal): nothing for the simulator."""
    _one("mavlink_signal", i)
    return []


#: (unit, type) → the simulator commands for instance i (the `Send` tuples, param1..param7)
TABLE: dict[tuple[int, int], Callable[[int], list[Send]]] = {
    (M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_OFF):
        lambda i: [(fl.GPS_LOSS, 1.0, NAN, NAN, NAN, NAN, NAN)],  # no HIL_GPS at all
    (M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_WRONG):
        lambda i: [(fl.GPS_DEGRADE, 1.0, GPS_WRONG_OFFSET_M, 0.0, 0.0, NAN, NAN)],
    (M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_STUCK): _sensor_fault(fl.SENSOR_GPS, fl.MODE_STUCK),
    (M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_OK):
        lambda i: _clear(fl.GPS_LOSS, fl.GPS_DEGRADE) + _sensor_ok(fl.SENSOR_GPS)(i),
    (M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_TYPE_OFF):
        lambda i: [(fl.ROTOR_EFFICIENCY, _rotors(i), 0.0, NAN, NAN, NAN, NAN)],
    (M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_TYPE_OK): _motor_ok,
    (M.FAILURE_UNIT_SYSTEM_SERVO, M.FAILURE_TYPE_STUCK):
        lambda i: [(fl.SERVO_STUCK, _axis(i), NAN, NAN, NAN, NAN, NAN)],  # where it is
    (M.FAILURE_UNIT_SYSTEM_SERVO, M.FAILURE_TYPE_OK): _servo_ok,
    (M.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL, M.FAILURE_TYPE_OFF): _local,
    (M.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL, M.FAILURE_TYPE_OK): _local,
}
#: MAVLink's sensor units → the simulator's sensor numbers (simlink.failure_link.SENSORS)
SENSOR_UNITS = {M.FAILURE_UNIT_SENSOR_ACCEL: fl.SENSOR_ACCEL, M.FAILURE_UNIT_SENSOR_GYRO: fl.SENSOR_GYRO,
                M.FAILURE_UNIT_SENSOR_MAG: fl.SENSOR_MAG, M.FAILURE_UNIT_SENSOR_BARO: fl.SENSOR_BARO,
                M.FAILURE_UNIT_SYSTEM_BATTERY: fl.SENSOR_BATTERY}
_MODES = {M.FAILURE_TYPE_OFF: fl.MODE_OFF, M.FAILURE_TYPE_STUCK: fl.MODE_STUCK,
          M.FAILURE_TYPE_WRONG: fl.MODE_WRONG}
for _u, _s in SENSOR_UNITS.items():
    for _t, _m in _MODES.items():
        if not (_s == fl.SENSOR_BATTERY and _m == fl.MODE_STUCK):  # a battery cannot stick
            TABLE[(_u, _t)] = _sensor_fault(_s, _m)
    TABLE[(_u, M.FAILURE_TYPE_OK)] = _sensor_ok(_s)

#: what each (unit, type) does and what answers it (the docs' table; tests check every row)
EFFECT: dict[tuple[int, int], str] = {
    (M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_OFF): "no HIL_GPS: dead reckoning, then the GPS-loss failsafe",
    (M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_STUCK):
        "the fix at the onset repeated as new fixes: `GPS #0 fail: STALE!`, innovations as it moves",
    (M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_WRONG):
        f"the fixes {GPS_WRONG_OFFSET_M:g} m north: `GPS position innovation test failed`, then a reset to them",
    (M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_TYPE_OFF): "rotor 1 (upper), 2 (lower), 0 both: no thrust",
    (M.FAILURE_UNIT_SYSTEM_SERVO, M.FAILURE_TYPE_STUCK): "swashplate servo 1 (cx), 2 (cy), 0 both held where it is",
    (M.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL, M.FAILURE_TYPE_OFF):
        "nothing sent, nothing heard but MAV_CMD_INJECT_FAILURE: the GCS-loss failsafe (NAV_DLL_ACT)",
}
_WHAT = {fl.SENSOR_ACCEL: ("accelerometer", "Accel"), fl.SENSOR_GYRO: ("gyro", "Gyro"),
         fl.SENSOR_MAG: ("magnetometer", "Mag"), fl.SENSOR_BARO: ("barometer", "Baro")}
for _u, _s in SENSOR_UNITS.items():
    if _s == fl.SENSOR_BATTERY:
        EFFECT[(_u, M.FAILURE_TYPE_OFF)] = "reads 0 V, 0 %: the battery-critical failsafe (Land)"
        EFFECT[(_u, M.FAILURE_TYPE_WRONG)] = "the gauge reads 10 % of the charge: the battery-low failsafe (Return)"
        continue
    _name_, _id = _WHAT[_s]
    EFFECT[(_u, M.FAILURE_TYPE_OFF)] = f"no {_name_} samples: `{_id} #0 fail: TIMEOUT!`" + (
        "; the height from GPS" if _s == fl.SENSOR_BARO else
        "; the estimate is lost: the measurement-loss failsafe" if _s in (fl.SENSOR_ACCEL, fl.SENSOR_GYRO) else "")
    EFFECT[(_u, M.FAILURE_TYPE_STUCK)] = f"the last value repeated: `{_id} #0 fail: STALE!`"
    EFFECT[(_u, M.FAILURE_TYPE_WRONG)] = {
        fl.SENSOR_ACCEL: "+3 m/s² on body z: `GPS velocity innovation test failed`; one IMU, nothing to "
                         "vote against: in a 3 m hover the vehicle descends into the ground in 1.6 s",
        fl.SENSOR_GYRO: "+0.3 rad/s of yaw rate: `Mag heading innovation test failed`",
        fl.SENSOR_MAG: "a 0.4 G hard-iron offset: `Mag heading innovation test failed`, yaw resets",
        fl.SENSOR_BARO: "20 m too high: `Baro height innovation test failed`",
    }[_s]
#: wall time [s] the ACK and STATUSTEXT of a MAVLink signal OFF have to leave before the cut
LINK_CUT_DELAY_S = 0.5


def _name(enum: str, v: int) -> str:
    e = M.enums[enum].get(v)
    return e.name.removeprefix(enum + "_").lower() if e is not None else str(v)


def _int(v: float, what: str) -> int:
    if not (math.isfinite(v) and v == int(v) and v >= 0):
        raise ValueError(f"{what} {v:g} must be an integer >= 0")
    return int(v)


class FailureInjectService:
    """Answers MAV_CMD_INJECT_FAILURE and relays it to the simulator (module doc)."""

    def __init__(self, commands: CommandService, registry: ParamRegistry, text: StatusTextService,
                 sim_addr: tuple[str, int] | None, sysid: int,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.registry = registry
        self.text = text
        self.sim_addr = sim_addr
        self.sysid = sysid
        self.clock = clock
        self._mav = M.MAVLink(None, srcSystem=sysid, srcComponent=M.MAV_COMP_ID_AUTOPILOT1)
        self._parser = M.MAVLink(None)
        self._parser.robust_parsing = True
        self._sock: socket.socket | None = None
        # commands sent and not yet answered: [bytes, tries, last send time, what, quiet]
        self._waiting: list[list] = []
        self._quiet = False
        self._chunks: list[str] = []
        self.injected = 0
        self.links: list[Link] = []  # the ground-station links (the services set them)
        self.link_off = False  # MAVLink signal OFF: the links are cut (module doc)
        self._cut_at = math.inf  # when to cut them (after the OFF's answer left)
        self.dropped = 0  # messages not heard while the links were cut
        commands.register(M.MAV_CMD_INJECT_FAILURE, self._on_inject)

    def _on_inject(self, link: Link, peer: Peer, a: CommandArgs) -> Result:
        if int(self.registry.get("SYS_FAILURE_EN")) == 0:
            return M.MAV_RESULT_DENIED, "failure injection disabled (SYS_FAILURE_EN = 0)"
        try:
            unit = _int(a.p[0], "param1 failure unit")
            typ = _int(a.p[1], "param2 failure type")
            inst = 0 if math.isnan(a.p[2]) else _int(a.p[2], "param3 instance")
        except ValueError as e:
            return M.MAV_RESULT_DENIED, str(e)
        what = f"{_name('FAILURE_UNIT', unit)} {_name('FAILURE_TYPE', typ)}" + \
            (f" instance {inst}" if inst else "")
        plan = TABLE.get((unit, typ))
        if plan is None:
            return M.MAV_RESULT_UNSUPPORTED, f"failure {what} is not simulated"
        try:
            sends = plan(inst)
        except ValueError as e:
            return M.MAV_RESULT_DENIED, str(e)
        if unit == M.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL:
            self._signal(typ == M.FAILURE_TYPE_OFF)
        elif self.sim_addr is None:
            return M.MAV_RESULT_UNSUPPORTED, "no simulator link to inject failures into"
        for s in sends:
            msg = M.MAVLink_command_long_message(self.sysid, fl.SIM_COMPID, fl.FAILURE_COMMAND, 0, *s)
            self._send([msg.pack(self._mav), 0, 0.0, what, s[0] == fl.CLEAR])
        self.injected += 1
        if typ == M.FAILURE_TYPE_OK:
            self.text.info(f"failure injection: {_name('FAILURE_UNIT', unit)} restored")
        else:
            self.text.warning(f"failure injected: {what}")
        return M.MAV_RESULT_ACCEPTED

    def _signal(self, off: bool) -> None:
        """MAVLink signal OFF: cut the links once the answer has left; OK: restore them now (the
        ACK of the OK goes out)."""
        if off:
            self._cut_at = self.clock() + LINK_CUT_DELAY_S
            return
        self._cut_at = math.inf
        self.link_off = False
        for ln in self.links:
            ln.muted = False

    def hears(self, msg) -> bool:
        """Whether a received message is heard (everything but MAV_CMD_INJECT_FAILURE is lost
        while the links are cut)."""
        if not self.link_off:
            return True
        if msg.get_type() in ("COMMAND_LONG", "COMMAND_INT") and msg.command == M.MAV_CMD_INJECT_FAILURE:
            return True
        self.dropped += 1
        return False

    def _send(self, w: list) -> None:
        if self._sock is None:
            self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._sock.setblocking(False)
        try:
            self._sock.sendto(w[0], self.sim_addr)  # type: ignore[arg-type]
        except OSError:
            pass  # the simulator not listening: resent until TRIES, then said
        w[1] += 1
        w[2] = self.clock()
        if w not in self._waiting:
            self._waiting.append(w)

    def poll(self) -> None:
        """Read the simulator's answers (without blocking); resend what it has not answered; cut
        the links when a MAVLink signal OFF is due."""
        if self.clock() >= self._cut_at:
            self._cut_at = math.inf
            self.link_off = True
            for ln in self.links:
                ln.muted = True
        if self._sock is None:
            return
        while True:
            try:
                data = self._sock.recv(65535)
            except (BlockingIOError, ConnectionRefusedError):
                break
            for m in self._parser.parse_buffer(data) or []:
                t = m.get_type()
                if t == "COMMAND_ACK" and self._waiting:
                    w = self._waiting.pop(0)  # answered in order: one socket, one simulator
                    # an OK's clear of a type with nothing to clear: refused, and not news
                    self._quiet = w[4] and m.result != M.MAV_RESULT_ACCEPTED
                elif t == "STATUSTEXT" and not self._quiet:
                    self._text_chunk(m)
        now = self.clock()
        for w in list(self._waiting):
            if now - w[2] < ACK_TIMEOUT_S:
                continue
            if w[1] >= TRIES:
                self._waiting.remove(w)
                self.text.error(f"failure {w[3]}: the simulator did not answer")
            else:
                self._send(w)

    def _text_chunk(self, m) -> None:
        """The simulator's STATUSTEXT, its chunks (MAVLink 2: one id, 50 bytes each) joined."""
        raw = m.text if isinstance(m.text, str) else m.text.decode("ascii", "replace")
        self._chunks.append(raw)
        if m.id == 0 or len(raw.encode()) < 50:
            self.text.say(m.severity, "simulator: " + "".join(self._chunks))
            self._chunks = []

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
