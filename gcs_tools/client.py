"""A reusable pymavlink ground-station client: what `coax-gcs` and `coax-sitl demo` fly with.

One `VehicleClient` holds one MAVLink connection and speaks the MAVLink microservices the way
QGroundControl and MAVSDK do, one module per service under `gcs_tools.mavlink` (as
`autopilot.mavlink` is on the vehicle side):

- `connection`: the link, our HEARTBEAT, the receive loop and the waits; connect waits for a
  HEARTBEAT of the vehicle's autopilot component (sysid, compid 1);
- `commands`: COMMAND_LONG / COMMAND_INT, waiting for the COMMAND_ACK of that command, retried;
  a refusal raises `CommandError` with the MAV_RESULT name and the vehicle's STATUSTEXT reason;
- `params`: PARAM_REQUEST_LIST (missing indices re-requested by index), PARAM_REQUEST_READ,
  PARAM_SET (the echoed PARAM_VALUE tells whether it was accepted);
- `missions`: the upload / download / clear handshakes with MISSION_INT items (1.5 s timeouts,
  5 retries, the protocol defaults), for plan, fence and rally lists;
- `offboard`: SET_POSITION_TARGET_LOCAL_NED with position, velocity and acceleration feed-forward;
- `telemetry`: every received message updates one `Telemetry` snapshot (mode, armed, landed
  state, position, velocity, attitude, the controller's DEBUG_VECT / NAMED_VALUE_FLOAT, link
  counters);
- `simulator`: the simulator's own component (disturbance and failure injection).

The ground station imports no onboard code: mode ids, geodesy, the signing-key format and the
injection encoding are the link contract's (`simlink`). Frames: everything here is as on the
wire, NED/FRD (MAVLink); the CLI converts user input. Timeouts are wall-clock seconds (a ground
station's clock), whatever the SITL speed.
"""

from __future__ import annotations

from typing import Any

from gcs_tools.mavlink.commands import (
    COMMAND_ACK_TIMEOUT_S,
    COMMAND_TRIES,
    MODE_NAMES,
    CommandService,
    mode_id,
)
from gcs_tools.mavlink.connection import DEFAULT_CONNECT, GCS_COMPID, GCS_SYSID, Connection
from gcs_tools.mavlink.errors import (
    CommandError,
    GcsError,
    M,
    MissionError,
    NoVehicle,
    ParamError,
    cmd_name,
    enum_name,
)
from gcs_tools.mavlink.missions import (
    GLOBAL_FRAMES,
    ITEM_RETRIES,
    ITEM_TIMEOUT_S,
    MISSION_RETRIES,
    MISSION_TIMEOUT_S,
    MissionService,
    WireItem,
)
from gcs_tools.mavlink.offboard import OffboardService
from gcs_tools.mavlink.params import ParamService
from gcs_tools.mavlink.simulator import SimComponent
from gcs_tools.mavlink.telemetry import SNAPSHOT_TYPES, Telemetry

__all__ = [
    "COMMAND_ACK_TIMEOUT_S", "COMMAND_TRIES", "DEFAULT_CONNECT", "GCS_COMPID", "GCS_SYSID",
    "GLOBAL_FRAMES", "ITEM_RETRIES", "ITEM_TIMEOUT_S", "MISSION_RETRIES", "MISSION_TIMEOUT_S",
    "MODE_NAMES", "SNAPSHOT_TYPES", "CommandError", "GcsError", "M", "MissionError", "NoVehicle",
    "ParamError", "SimComponent", "Telemetry", "VehicleClient", "WireItem", "cmd_name",
    "enum_name", "mode_id",
]


class _OfLink:
    """A `VehicleClient` attribute that is its connection's (read and written through), so the
    client's state has one owner: the telemetry `tm`, the STATUSTEXT log `texts`, the callbacks
    `listeners` / `tickers`, the pymavlink `conn` / `mav`, the ids and the timing knobs."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, obj: VehicleClient | None, owner: type | None = None) -> Any:
        return self if obj is None else getattr(obj.link, self.name)

    def __set__(self, obj: VehicleClient, value: Any) -> None:
        setattr(obj.link, self.name, value)


class VehicleClient:
    """One vehicle over one MAVLink connection: the services of `gcs_tools.mavlink` over one
    `Connection`, their methods offered here under the names the CLI and the tests use."""

    def __init__(self, connect: str = DEFAULT_CONNECT, sysid: int = 1, compid: int = 1,
                 timeout: float = 10.0, source_system: int = GCS_SYSID,
                 source_component: int = GCS_COMPID) -> None:
        link = Connection(connect, sysid, compid, timeout, source_system, source_component)
        self.link = link
        self.commands = CommandService(link)
        self.params = ParamService(link)
        self.missions = MissionService(link)
        self.offboard = OffboardService(link)
        # the connection's
        self.close = link.close
        self.send = link.send
        self.pump = link.pump
        self.drain = link.drain
        self.wait = link.wait
        self.wait_until = link.wait_until
        self.wait_ready_to_arm = link.wait_ready_to_arm
        self.connect = link.connect
        self.recent_text = link.recent_text
        self.snapshot = link.snapshot
        self.wait_landed = link.wait_landed
        # commands
        c = self.commands
        self.command = c.command
        self.arm, self.disarm = c.arm, c.disarm
        self.takeoff, self.land, self.rtl, self.hold = c.takeoff, c.land, c.rtl, c.hold
        self.set_mode = c.set_mode
        self.goto_global, self.goto_local = c.goto_global, c.goto_local
        self.home_or_fail, self.local_to_global = c.home_or_fail, c.local_to_global
        self.mission_start = c.mission_start
        # parameters, missions, offboard
        self.param_list = self.params.param_list
        self.param_get = self.params.param_get
        self.param_set = self.params.param_set
        self.mission_upload = self.missions.mission_upload
        self.mission_download = self.missions.mission_download
        self.mission_clear = self.missions.mission_clear
        self.send_setpoint = self.offboard.send_setpoint

    def __enter__(self) -> VehicleClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ the connection's state
    target = _OfLink()
    tm = _OfLink()
    texts = _OfLink()
    listeners = _OfLink()
    tickers = _OfLink()
    conn = _OfLink()
    mav = _OfLink()
    url = _OfLink()
    sysid = _OfLink()
    compid = _OfLink()
    timeout = _OfLink()
    heartbeat_s = _OfLink()
    ticker_s = _OfLink()
