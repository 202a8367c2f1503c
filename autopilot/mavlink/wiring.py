"""Wiring the services into ``coax-autopilot``.

``GcsServices`` has the ``service(wall)`` / ``close()`` calls the app's loop makes. It opens the
GCS and API links of the SITL instance (PX4's ports: send to 14550+N from 18570+N, to 14540+N from
14580+N) plus any ``--mavlink`` endpoints, and keeps the parameter and mission files in the
state directory (``params-<sysid>.yaml``, ``missions-<sysid>.json``, ``signing-<sysid>.json``;
the generated component metadata in ``metadata-<sysid>/``, served over FTP).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from autopilot.commander.commander import Commander
from simlink.ports import LOCALHOST

from .adapter import CoreSnapshotSource
from .links import Endpoint, Link, LinkError, parse_endpoint
from .services import API_LINK_NAME, MavlinkServices

if TYPE_CHECKING:
    from autopilot.parts import AutopilotParts
    from simlink.ports import Endpoints

log = logging.getLogger(__name__)


#: the services run at most this often (wall clock) [s]. Why not every 500 Hz tick: a pass
#: costs about as much as a control tick, and a ground station cannot tell 5 ms of latency
#: (streams run up to 200 Hz); between passes the loop only ticks (events are kept, see
#: `AutopilotCore.take_events`).
POLL_PERIOD_S = 0.005


#: ``--signing-trusted`` short names of the SITL's two links
TRUSTED_ALIASES = {"gcs": "autopilot GCS link", "api": "autopilot API link"}


def trusted_link_names(specs: Sequence[str], link_names: Sequence[str]) -> list[str]:
    """``--signing-trusted`` values (gcs, api, or a ``--mavlink`` endpoint as written) → link
    names; LinkError naming the value that matches no link."""
    out = []
    for spec in specs:
        name = TRUSTED_ALIASES.get(spec, spec)
        if name not in link_names:
            raise LinkError(f"--signing-trusted {spec!r}: not a link (gcs, api or a --mavlink "
                            "endpoint as given)")
        out.append(name)
    return out


def param_file_path(state_dir: str | Path, sysid: int) -> Path:
    """Where the parameters of vehicle `sysid` are stored between runs."""
    return Path(state_dir) / f"params-{sysid}.yaml"


class GcsServices:
    """The full MAVLink services behind the interface the app loop uses."""

    def __init__(
        self,
        ep: Endpoints,
        parts: AutopilotParts,
        home: tuple[float, float, float],
        *,
        state_dir: str | Path = "./coax-state",
        extra: Sequence[str] = (),
        tap: Callable[[bytes], None] | None = None,
        bind_host: str = "0.0.0.0",
        signing_key: bytes | None = None,
        signing_trusted: Sequence[str] = (),
        log_dir: str | Path | None = None,
        identity: str | None = None,
        sim_addr: tuple[str, int] | None = None,
    ) -> None:
        commander, registry = parts.commander, parts.registry
        if not isinstance(commander, Commander) or registry is None:
            raise TypeError("the MAVLink services serve a Commander and its parameter registry")
        endpoints = [
            Endpoint("autopilot GCS link", (bind_host, ep.gcs_local), (LOCALHOST, ep.gcs_remote)),
            Endpoint(API_LINK_NAME, (bind_host, ep.api_local), (LOCALHOST, ep.api_remote)),
        ] + [parse_endpoint(s) for s in extra]
        trusted = trusted_link_names(signing_trusted, [e.name for e in endpoints])
        links: list[Link] = []
        try:
            for e in endpoints:
                links.append(Link(e, ep.sysid, 1, tap=tap))
        except LinkError:
            for ln in links:
                ln.close()
            raise
        state = Path(state_dir)
        src = CoreSnapshotSource(parts.core, commander, home)
        self._last_poll = -math.inf
        self.services = MavlinkServices(
            registry,
            commander,
            src,
            links,
            sysid=ep.sysid,
            param_file=param_file_path(state, ep.sysid),
            mission_file=state / f"missions-{ep.sysid}.json",
            signing_file=state / f"signing-{ep.sysid}.json",
            metadata_dir=state / f"metadata-{ep.sysid}",
            signing_key=signing_key,
            signing_trusted=trusted,
            thrust_max=parts.airframe.thrust_max,
            tap=tap,
            log_dir=log_dir,
            sim_addr=sim_addr if sim_addr is not None else (LOCALHOST, ep.sim_port),
        )
        if identity is not None:  # `--identity`: as a PARAM_SET of MAV_IDENTITY (stored)
            registry.set("MAV_IDENTITY", identity)
        for ln in links:
            remote = ln.endpoint.remote
            log.info("MAVLink %s: udp :%d%s", ln.name, ln.local_port,
                     f" -> {remote[0]}:{remote[1]}" if remote else " (answers whoever speaks)")

    def service(self, wall: float, behind: Callable[[], bool] | None = None) -> None:
        """One bounded pass of every service (receive, answer, stream), at most every
        POLL_PERIOD_S of wall time; call once per control tick (and while idle). The services pull
        the vehicle's state when they need it; an arming or mode change sends a HEARTBEAT at once
        (IdentityService.poll), so each flight's .tlog starts with one. Between the passes a log
        download's link is served (`MavlinkServices.poll_downloads`) unless `behind()` says the
        loop is late (the simulator's next exchange already waits): the download then gets only
        the full passes, and the ticks catch up first."""
        if wall - self._last_poll < POLL_PERIOD_S and wall >= self._last_poll:
            self.services.poll_downloads(wall, behind)
            return
        self._last_poll = wall
        self.services.poll(wall)

    def close(self) -> None:
        self.services.close()
