"""The options ``coax-autopilot`` shares with ``coax-sitl``, defined once: ``coax-sitl`` offers
them and passes them on to the autopilot it starts (`sitl_tools.launcher`), so both parsers take
them from here (same names, defaults and help): the vehicle's instance and GCS port, and the
flight logs. Imports nothing: the launcher pays for no onboard code by using it.
"""

from __future__ import annotations

import argparse


def add_log_options(p: argparse.ArgumentParser) -> None:
    """--log-dir, --csv, --csv-gz (docs/logs.md)."""
    p.add_argument("--log-dir", default="./logs", help="flight logs directory (default ./logs)")
    p.add_argument("--csv", action="store_true",
                   help="also write the per-tick CSV of each flight (≈ 3× the .ulg's size; "
                        "the default record is the .ulg, docs/logs.md)")
    p.add_argument("--csv-gz", action="store_true",
                   help="write the per-tick CSV gzip-compressed, as .csv.gz (≈ 2.4× smaller)")


def add_port_options(p: argparse.ArgumentParser) -> None:
    """--instance, --gcs-port, --api-port (PX4's port map, docs/mavlink.md#links-and-ports)."""
    p.add_argument("--instance", type=int, default=0,
                   help="SITL instance N (PX4's port map, docs/mavlink.md#links-and-ports): the "
                        "vehicle binds 18570+N and 14580+N, simulator 4560+N, MAVLink sysid N + 1 "
                        "(default 0)")
    p.add_argument("--gcs-port", type=int, default=None, metavar="PORT",
                   help="where the GCS link sends (default 14550 for every instance, as PX4's "
                        "mavlink start -o)")
    p.add_argument("--api-port", type=int, default=None, metavar="PORT",
                   help="where the API link sends (default 14540+N, 14549 from instance 10 on, "
                        "PX4's map; a port of its own keeps side-by-side SITLs apart)")
