"""The flight-log options of ``coax-autopilot``, defined once: ``coax-sitl`` offers the same
options and passes them on to the autopilot it starts (`sitl_tools.launcher`), so both parsers
take them from here (same names, defaults and help). Imports nothing: the launcher pays for no
onboard code by using it.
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
