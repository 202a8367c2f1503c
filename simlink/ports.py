"""Ports and MAVLink system id of one SITL instance (PX4 SITL's port map), and bind errors.

PX4's map (docs/mavlink.md "Ports"), for instance N:

- ground-station link: bound to 18570 + N, sends to 14550 for every instance (one
  QGroundControl on 14550 sees them all; it tells them apart by system id);
- API / offboard link: bound to 14580 + N, sends to 14540 + N (MAVSDK's
  ``udpin://0.0.0.0:14540 + N``); from instance 10 on to 14549, shared, as PX4 does, because
  14540 + 10 would be 14550, the ground station's port;
- simulator link: 4560 + N; MAVLink system id N + 1.

Instances 0..MAX_INSTANCE: system ids 1..250, PX4's MAV_SYS_ID range. In that range no bound
(local) port of one instance is a port another instance binds or sends to (`all_bound_ports`,
checked by tests/unit/test_ports.py), so vehicles never hear each other's traffic.
"""

from __future__ import annotations

import errno
from dataclasses import dataclass

SIM_PORT = 4560  # simulator link, the simulator listens (UDP here; PX4 uses TCP)
GCS_LOCAL_PORT = 18570  # ground-station link: autopilot's bound port ...
GCS_REMOTE_PORT = 14550  # ... sending to QGC / MAVProxy (the same port for every instance)
API_LOCAL_PORT = 14580  # API / offboard link: autopilot's bound port ...
API_REMOTE_PORT = 14540  # ... sending to MAVSDK (+ N up to API_REMOTE_LAST)
API_REMOTE_LAST = 14549  # the API remote of instances ≥ 10 (PX4: avoids 14550)
LOCALHOST = "127.0.0.1"
MAX_SYSID = 250  # PX4's MAV_SYS_ID maximum
MAX_INSTANCE = MAX_SYSID - 1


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

    def bound_ports(self) -> tuple[int, int, int]:
        """The ports this instance's processes bind (simulator, GCS link, API link)."""
        return (self.sim_port, self.gcs_local, self.api_local)

    def ground_station_lines(self) -> list[str]:
        """What a user connects to (printed by `coax-sitl`)."""
        return [
            f"GCS link: udp {LOCALHOST}:{self.gcs_remote} (vehicle sends from udp port "
            f"{self.gcs_local}; QGroundControl / mavproxy.py --master=udpin:0.0.0.0:{self.gcs_remote})",
            f"API link: udp {LOCALHOST}:{self.api_remote} (vehicle sends from udp port "
            f"{self.api_local}; MAVSDK udpin://0.0.0.0:{self.api_remote})",
            f"simulator link: udp {LOCALHOST}:{self.sim_port}; MAVLink system id {self.sysid}; "
            f"coax-gcs --instance {self.instance}",
        ]


def check_instance(instance: object) -> int:
    """`instance` if it is in PX4's map, else ValueError with one line."""
    if not isinstance(instance, int) or isinstance(instance, bool) or not 0 <= instance <= MAX_INSTANCE:
        raise ValueError(f"--instance must be an integer in [0, {MAX_INSTANCE}] (system ids "
                         f"1..{MAX_SYSID}, PX4's port map), got {instance!r}")
    return instance


def all_bound_ports() -> frozenset[int]:
    """Every port some instance 0..MAX_INSTANCE binds."""
    out: set[int] = set()
    for n in range(MAX_INSTANCE + 1):
        out.update(endpoints(n).bound_ports())
    return frozenset(out)


def check_gcs_port(port: object, option: str = "--gcs-port") -> int:
    """A `--gcs-port` / `--api-port` (where the GCS / API link sends instead of PX4's 14550 /
    14540 + N): a UDP port that is no port of the map (a bound port or an API remote), else
    ValueError with one line."""
    if not isinstance(port, int) or isinstance(port, bool) or not 1 <= port <= 65535:
        raise ValueError(f"{option} must be a UDP port in [1, 65535], got {port!r}")
    taken = API_REMOTE_PORT <= port <= API_REMOTE_LAST or port in all_bound_ports()
    if taken or (option == "--api-port" and port == GCS_REMOTE_PORT):
        raise ValueError(f"{option} {port} is a port of the SITL port map (14540-14550, "
                         f"4560/14580/18570 + instance); pick another")
    return port


def endpoints(instance: int = 0, gcs_port: int | None = None, api_port: int | None = None) -> Endpoints:
    """Ports and sysid of instance N (PX4's map, module doc); `gcs_port` / `api_port` replace
    14550 / 14540 + N as the GCS / API link's remote (`--gcs-port`, `--api-port`, as PX4's
    ``mavlink start -o``; the tests give each SITL ports of its own)."""
    n = check_instance(instance)
    return Endpoints(
        instance=n,
        sim_port=SIM_PORT + n,
        gcs_local=GCS_LOCAL_PORT + n,
        gcs_remote=GCS_REMOTE_PORT if gcs_port is None else check_gcs_port(gcs_port),
        api_local=API_LOCAL_PORT + n,
        api_remote=(check_gcs_port(api_port, "--api-port") if api_port is not None
                    else API_REMOTE_PORT + n if n <= API_REMOTE_LAST - API_REMOTE_PORT else API_REMOTE_LAST),
        sysid=n + 1,
    )


class PortError(RuntimeError):
    """A port a SITL process must bind is taken (or cannot be bound); the message names it."""


def bind_error(what: str, host: str, port: int, err: OSError) -> PortError:
    """One clear line for a failed bind."""
    if err.errno == errno.EADDRINUSE:
        return PortError(f"{what}: UDP port {port} is already in use")
    return PortError(f"{what}: cannot bind UDP {host}:{port}: {err.strerror}")
