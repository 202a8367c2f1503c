"""The autopilot's MAVLink ground-station services, one module per microservice (as MAVSDK's
plugins): links, identity (heartbeat, version, modes), telemetry streams, parameters, commands,
actions, missions (plan / fence / rally), offboard and STATUSTEXT. ``MavlinkServices`` ties
them together behind one ``poll(now)`` per control tick."""

from .links import Endpoint, Link, LinkError, parse_endpoint
from .services import DEFAULT_RATES_HZ, MavlinkServices
from .vehicle import HomePosition, VehicleSnapshot

__all__ = [
    "DEFAULT_RATES_HZ",
    "Endpoint",
    "HomePosition",
    "Link",
    "LinkError",
    "MavlinkServices",
    "VehicleSnapshot",
    "parse_endpoint",
]
