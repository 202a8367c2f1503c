"""Ports and MAVLink system id of one SITL instance (PX4 SITL convention), and bind errors.

Instance N offsets every port by N and has system id N + 1, so several vehicles run side by side.
"""

from __future__ import annotations

import errno
from dataclasses import dataclass

SIM_PORT = 4560  # simulator link, the simulator listens (UDP here; PX4 uses TCP)
GCS_LOCAL_PORT = 18570  # ground-station link: autopilot's bound port ...
GCS_REMOTE_PORT = 14550  # ... sending to QGC / MAVProxy
API_LOCAL_PORT = 14580  # API / offboard link: autopilot's bound port ...
API_REMOTE_PORT = 14540  # ... sending to MAVSDK
LOCALHOST = "127.0.0.1"
MAX_INSTANCE = 99


@dataclass(frozen=True, slots=True)
class Endpoints:
    """Every port of one SITL instance and its MAVLink system id."""

    instance: int
    sim_port: int
    gcs_local: int
    gcs_remote: int
    api_local: int
    api_remote: int
    sysid: int

    def ground_station_lines(self) -> list[str]:
        """What a user connects to (printed by `coax-sitl`)."""
        return [
            f"GCS link: udp {LOCALHOST}:{self.gcs_remote} (vehicle sends from udp port "
            f"{self.gcs_local}; QGroundControl / mavproxy.py --master=udpin:0.0.0.0:{self.gcs_remote})",
            f"API link: udp {LOCALHOST}:{self.api_remote} (vehicle sends from udp port "
            f"{self.api_local}; MAVSDK udpin://0.0.0.0:{self.api_remote})",
            f"simulator link: udp {LOCALHOST}:{self.sim_port}; MAVLink system id {self.sysid}",
        ]


def endpoints(instance: int = 0) -> Endpoints:
    """Ports and sysid of instance N: every port + N, sysid N + 1 (as PX4 multi-vehicle SITL)."""
    if not isinstance(instance, int) or isinstance(instance, bool) or not 0 <= instance <= MAX_INSTANCE:
        raise ValueError(f"--instance must be an integer in [0, {MAX_INSTANCE}], got {instance!r}")
    n = instance
    return Endpoints(
        instance=n,
        sim_port=SIM_PORT + n,
        gcs_local=GCS_LOCAL_PORT + n,
        gcs_remote=GCS_REMOTE_PORT + n,
        api_local=API_LOCAL_PORT + n,
        api_remote=API_REMOTE_PORT + n,
        sysid=n + 1,
    )


class PortError(RuntimeError):
    """A port a SITL process must bind is taken (or cannot be bound); the message names it."""


def bind_error(what: str, host: str, port: int, err: OSError) -> PortError:
    """One clear line for a failed bind."""
    if err.errno == errno.EADDRINUSE:
        return PortError(f"{what}: UDP port {port} is already in use")
    return PortError(f"{what}: cannot bind UDP {host}:{port}: {err.strerror}")
