"""`status` and `watch`: the human (or JSON) view of the vehicle's telemetry."""

from __future__ import annotations

import json
import math
import sys
import time

from gcs_tools.cli.common import CliError, fmt3, open_client, print_json
from gcs_tools.client import Telemetry

SAT_BITS = ((1, "thrust-hi"), (2, "thrust-lo"), (4, "roll"), (8, "pitch"), (16, "yaw"),
            (32, "held"))


def _sat_text(bits: float | None) -> str:
    if bits is None:
        return "—"
    b = int(bits)
    names = [n for k, n in SAT_BITS if b & k]
    return ",".join(names) if names else "none"


def status_lines(tm: Telemetry) -> list[str]:
    """The human view of one telemetry snapshot (status and watch)."""
    d = tm.as_dict()
    att = tuple(math.degrees(a) for a in tm.attitude)
    ql = tm.link_quality
    lines = [
        f"mode {tm.mode:<9} {'ARMED' if tm.armed else 'disarmed':<9} landed state "
        f"{d['landed_state']:<10} status {d['system_status']}   t={tm.time_boot_s:.2f} s",
        f"position NED  {fmt3(tm.pos_ned, ' m')}   alt {tm.alt_rel:.2f} m above home",
        f"velocity NED  {fmt3(tm.vel_ned, ' m/s')}",
        f"attitude      roll {att[0]:+.1f}°  pitch {att[1]:+.1f}°  yaw {att[2]:+.1f}°",
        f"reference NED {fmt3(tm.ref_pos_ned, ' m')}",
        f"track error   {fmt3(tm.vectors.get('ERR_POS'), ' m', 3)}",
        f"FTDO ϑ1       {fmt3(tm.vectors.get('FTDO_TH1'), ' m/s²', 3)}",
        f"FTDO ϑ2       {fmt3(tm.vectors.get('FTDO_TH2'), ' rad/s²', 3)}",
        f"saturation    {_sat_text(tm.values.get('CTL_SAT'))}",
        f"mission       item {tm.mission_seq}/{tm.mission_total} {d['mission']['state']}",
        f"link          {('%.1f %%' % (100 * ql)) if ql == ql else '—'} received, vehicle-side "
        f"drop {tm.drop_rate_pct:.1f} %, battery {tm.battery_pct} %",
        f"control tick  cpu {tm.values.get('TICK_CPU', math.nan):.3f} ms  late max "
        f"{_late(tm.values.get('TICK_LATMX', math.nan))}  missed "
        f"{int(tm.values.get('TICK_MISS', 0))}",
    ]
    return lines


def _late(ms: float) -> str:
    """The vehicle's TICK_LATMX [ms]: NaN when it runs unpaced (no deadline, docs/mavlink.md)."""
    return f"{ms:.3f} ms" if math.isfinite(ms) else "— (unpaced)"


def cmd_status(a) -> int:
    with open_client(a) as c:
        tm = c.snapshot(min(a.timeout, 3.0))
        if a.json:
            print_json(tm.as_dict())
        else:
            print("\n".join(status_lines(tm)))
    return 0


def cmd_watch(a) -> int:
    with open_client(a) as c:
        n = 0
        period = 1.0 / a.rate
        while a.count <= 0 or n < a.count:
            c.pump(period)
            tm = c.tm
            if time.monotonic() - tm.heartbeat_t > 3.0:
                raise CliError("vehicle lost: no heartbeat for 3 s")
            if a.json:
                print(json.dumps(tm.as_dict(), default=lambda o: None), flush=True)
            else:
                if sys.stdout.isatty():
                    sys.stdout.write("\x1b[H\x1b[2J")
                print("\n".join(status_lines(tm)) + ("" if sys.stdout.isatty() else "\n"),
                      flush=True)
            n += 1
    return 0
