"""Telemetry: every received message of the vehicle updates one `Telemetry` snapshot (mode,
armed, landed state, position, velocity, attitude, the controller's DEBUG_VECT /
NAMED_VALUE_FLOAT, link counters), as on the wire (NED/FRD, SI units)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from gcs_tools.mavlink.errors import M, enum_name, wire_text
from simlink.modes import mode_from_custom

Vec3 = tuple[float, float, float]
#: what a complete snapshot has heard at least once (the slowest stream is 1 Hz)
SNAPSHOT_TYPES = frozenset({"HEARTBEAT", "LOCAL_POSITION_NED", "ATTITUDE", "GLOBAL_POSITION_INT",
                            "EXTENDED_SYS_STATE", "SYS_STATUS", "MISSION_CURRENT", "DEBUG_VECT",
                            "NAMED_VALUE_FLOAT"})


@dataclass
class Telemetry:
    """The latest of everything the vehicle reports (NED/FRD, SI units, as on the wire)."""

    heartbeat_t: float = math.nan  # wall time of the last HEARTBEAT
    custom_mode: int = 0
    mode: str = "?"
    armed: bool = False
    system_status: int = 0
    landed_state: int = 0
    time_boot_s: float = math.nan  # vehicle (simulated) time of the last LOCAL_POSITION_NED
    pos_ned: Vec3 = (math.nan, math.nan, math.nan)
    vel_ned: Vec3 = (math.nan, math.nan, math.nan)
    attitude: Vec3 = (math.nan, math.nan, math.nan)  # roll, pitch, yaw [rad] (NED)
    rates: Vec3 = (math.nan, math.nan, math.nan)
    lat: float = math.nan
    lon: float = math.nan
    alt_amsl: float = math.nan
    alt_rel: float = math.nan
    home: tuple[float, float, float] | None = None  # lat, lon, alt AMSL
    home_local_ned: Vec3 | None = None
    vectors: dict[str, Vec3] = field(default_factory=dict)  # DEBUG_VECT by name (NED/FRD)
    values: dict[str, float] = field(default_factory=dict)  # NAMED_VALUE_FLOAT by name
    actuators: tuple[float, ...] = ()  # ACTUATOR_OUTPUT_STATUS: Ω1, Ω2 [rad/s], δcx, δcy [rad]
    mission_seq: int = 0
    mission_total: int = 0
    mission_state: int = 0
    reached: list[int] = field(default_factory=list)
    battery_pct: int = -1
    drop_rate_pct: float = 0.0  # SYS_STATUS drop_rate_comm (vehicle side)
    # SYS_STATUS MAV_SYS_STATUS_PREARM_CHECK: None until a SYS_STATUS that reports the bit
    prearm_ok: bool | None = None
    rx_messages: int = 0
    rx_lost: int = 0  # sequence gaps seen on our side
    seen: set[str] = field(default_factory=set)  # message types received from the vehicle

    @property
    def ref_pos_ned(self) -> Vec3 | None:
        """ξd = ξ − δ1 (ERR_POS is δ1 = ξ − ξd, NED)."""
        e = self.vectors.get("ERR_POS")
        if e is None or any(math.isnan(v) for v in self.pos_ned):
            return None
        return (self.pos_ned[0] - e[0], self.pos_ned[1] - e[1], self.pos_ned[2] - e[2])

    @property
    def link_quality(self) -> float:
        """Fraction of the vehicle's packets we received (from sequence numbers), 0..1."""
        n = self.rx_messages + self.rx_lost
        return self.rx_messages / n if n else math.nan

    def as_dict(self) -> dict:
        err = self.vectors.get("ERR_POS")
        return {
            "mode": self.mode,
            "armed": self.armed,
            "landed_state": enum_name("MAV_LANDED_STATE", self.landed_state, "MAV_LANDED_STATE_"),
            "system_status": enum_name("MAV_STATE", self.system_status, "MAV_STATE_"),
            "time_s": self.time_boot_s,
            "position_ned_m": list(self.pos_ned),
            "velocity_ned_mps": list(self.vel_ned),
            "attitude_rad": list(self.attitude),
            "global": {"lat": self.lat, "lon": self.lon, "alt_amsl": self.alt_amsl,
                       "alt_rel": self.alt_rel},
            "home": list(self.home) if self.home else None,
            "reference_ned_m": list(self.ref_pos_ned) if self.ref_pos_ned else None,
            "tracking_error_ned_m": list(err) if err else None,
            "ftdo_theta1_mps2": list(self.vectors["FTDO_TH1"]) if "FTDO_TH1" in self.vectors else None,
            "ftdo_theta2_radps2": list(self.vectors["FTDO_TH2"]) if "FTDO_TH2" in self.vectors else None,
            "saturation_bits": int(self.values["CTL_SAT"]) if "CTL_SAT" in self.values else None,
            "tick_cpu_ms": self.values.get("TICK_CPU"),
            # the largest lateness of the last report window (TICK_LATMX; NaN → None unpaced)
            "tick_late_max_ms": self.values.get("TICK_LATMX"),
            "ticks_missed": self.values.get("TICK_MISS"),
            "actuators": list(self.actuators),
            "mission": {"seq": self.mission_seq, "total": self.mission_total,
                        "state": enum_name("MISSION_STATE", self.mission_state, "MISSION_STATE_")},
            "battery_pct": self.battery_pct,
            "link_quality": self.link_quality,
        }


def update(tm: Telemetry, m) -> None:
    """Fold one message of the vehicle's autopilot component into `tm` (STATUSTEXT is the
    connection's: it reassembles chunks)."""
    t = m.get_type()
    tm.seen.add(t)
    if t == "HEARTBEAT":
        tm.heartbeat_t = time.monotonic()
        tm.custom_mode = m.custom_mode
        mode = mode_from_custom(m.custom_mode)
        tm.mode = mode.value if mode is not None else f"custom {m.custom_mode}"
        tm.armed = bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        tm.system_status = m.system_status
    elif t == "LOCAL_POSITION_NED":
        tm.pos_ned = (m.x, m.y, m.z)
        tm.vel_ned = (m.vx, m.vy, m.vz)
        tm.time_boot_s = m.time_boot_ms * 1e-3
    elif t == "ATTITUDE":
        tm.attitude = (m.roll, m.pitch, m.yaw)
        tm.rates = (m.rollspeed, m.pitchspeed, m.yawspeed)
    elif t == "GLOBAL_POSITION_INT":
        tm.lat, tm.lon = m.lat * 1e-7, m.lon * 1e-7
        tm.alt_amsl, tm.alt_rel = m.alt * 1e-3, m.relative_alt * 1e-3
    elif t == "EXTENDED_SYS_STATE":
        tm.landed_state = m.landed_state
    elif t == "HOME_POSITION":
        tm.home = (m.latitude * 1e-7, m.longitude * 1e-7, m.altitude * 1e-3)
        tm.home_local_ned = (m.x, m.y, m.z)
    elif t == "DEBUG_VECT":
        tm.vectors[wire_text(m.name)] = (m.x, m.y, m.z)
    elif t == "NAMED_VALUE_FLOAT":
        tm.values[wire_text(m.name)] = m.value
    elif t == "ACTUATOR_OUTPUT_STATUS":
        tm.actuators = tuple(m.actuator[: m.active])
    elif t == "MISSION_CURRENT":
        tm.mission_seq, tm.mission_total = m.seq, m.total
        tm.mission_state = m.mission_state
    elif t == "MISSION_ITEM_REACHED":
        tm.reached.append(m.seq)
    elif t == "SYS_STATUS":
        tm.battery_pct = m.battery_remaining
        tm.drop_rate_pct = m.drop_rate_comm / 100.0
        if m.onboard_control_sensors_present & M.MAV_SYS_STATUS_PREARM_CHECK:
            tm.prearm_ok = bool(m.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK)

