"""Flying a whole mission with the ground-station client, and its summary: the one flight path
of `coax-gcs fly` and of the SITL demo (`sitl_tools.demo`)."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from gcs_tools import missionfiles
from gcs_tools.client import M as MAV
from gcs_tools.client import VehicleClient
from gcs_tools.tracking import TrackingStats

AIRBORNE_M = 0.3  # [m] above home: the flight summary's statistics start above this


class FlightError(RuntimeError):
    """The mission flight failed (e.g. it did not finish in time); the message says why."""


@dataclass
class FlightSummary:
    """What `fly` and the demo print: duration, tracking error, peak disturbance estimates."""

    t_start: float = math.nan
    t_end: float = math.nan
    err: TrackingStats = field(default_factory=TrackingStats)
    theta1_peak: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    theta2_peak: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    sat_samples: int = 0
    samples: int = 0
    items_reached: int = 0
    items_total: int = 0

    def on_message(self, m) -> None:
        """Fed every message while airborne (DEBUG_VECT at 10 Hz carries δ1, ϑ1, ϑ2)."""
        t = m.get_type()
        if t == "DEBUG_VECT":
            name = m.name if isinstance(m.name, str) else m.name.decode()
            name = name.split("\x00", 1)[0]
            tt = m.time_usec * 1e-6
            if math.isnan(self.t_start):
                self.t_start = tt
            self.t_end = max(tt, self.t_end) if self.t_end == self.t_end else tt
            v = (m.x, m.y, m.z)
            if name == "ERR_POS":
                self.err.add(v, (0.0, 0.0, 0.0))  # δ1 = ξ − ξd
            elif name == "FTDO_TH1":
                self.theta1_peak = [max(a, abs(b)) for a, b in zip(self.theta1_peak, v, strict=True)]
            elif name == "FTDO_TH2":
                self.theta2_peak = [max(a, abs(b)) for a, b in zip(self.theta2_peak, v, strict=True)]
        elif t == "NAMED_VALUE_FLOAT":
            name = m.name if isinstance(m.name, str) else m.name.decode()
            if name.split("\x00", 1)[0] == "CTL_SAT":
                self.samples += 1
                self.sat_samples += 1 if int(m.value) & 31 else 0

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    def as_dict(self) -> dict:
        return {
            "duration_s": self.duration,
            "tracking_rms_m": list(self.err.rms_axes),
            "tracking_rms3_m": self.err.rms3,
            "tracking_max_m": self.err.max3,
            "theta1_peak_mps2": self.theta1_peak,
            "theta2_peak_radps2": self.theta2_peak,
            "saturation_fraction": self.sat_samples / self.samples if self.samples else 0.0,
            "items_reached": self.items_reached,
            "items_total": self.items_total,
        }

    def table(self) -> str:
        r = self.err.rms_axes
        rows = [
            ("flight duration (simulated)", f"{self.duration:.1f} s"),
            ("mission items reached", f"{self.items_reached} / {self.items_total}"),
            ("tracking error RMS N/E/D", f"{r[0] * 100:.1f} / {r[1] * 100:.1f} / {r[2] * 100:.1f} cm"),
            ("tracking error RMS 3-D", f"{self.err.rms3 * 100:.1f} cm"),
            ("tracking error max 3-D", f"{self.err.max3 * 100:.1f} cm"),
            ("peak |ϑ1| N/E/D (FTDO)", " / ".join(f"{v:.3f}" for v in self.theta1_peak) + " m/s²"),
            ("peak |ϑ2| roll/pitch/yaw", " / ".join(f"{v:.3f}" for v in self.theta2_peak) + " rad/s²"),
            ("time in saturation", f"{100 * self.sat_samples / max(self.samples, 1):.1f} %"),
        ]
        w = max(len(a) for a, _ in rows)
        line = "+" + "-" * (w + 2) + "+" + "-" * 30 + "+"
        out = [line] + [f"| {a:<{w}} | {b:<28} |" for a, b in rows] + [line]
        return "\n".join(out)


class Progress:
    """A one-line progress bar on a terminal; a line per change otherwise (logs, tests)."""

    def __init__(self, total: int, stream=None) -> None:
        self.total = max(total, 1)
        self.stream = stream or sys.stdout
        self.tty = self.stream.isatty()
        self.last = ""

    def show(self, done: int, note: str) -> None:
        n = 30
        k = int(n * min(done, self.total) / self.total)
        bar = f"[{'#' * k}{'.' * (n - k)}] {done}/{self.total} {note}"
        if self.tty:
            self.stream.write("\r" + bar.ljust(79)[:100])
            self.stream.flush()
        elif bar.split("] ")[1].split(" t=")[0] != self.last:
            self.last = bar.split("] ")[1].split(" t=")[0]
            print(bar, file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


#: how long a flight waits for the vehicle's pre-arm checks before arming anyway [s]
READY_TIMEOUT_S = 30.0


def fly_mission(c: VehicleClient, mf: missionfiles.MissionFile, *,
                on_item: Callable[[int], None] | None = None, takeoff_alt: float | None = None,
                flight_timeout: float = 600.0, progress: bool = True) -> FlightSummary:
    """Upload, arm, take off, fly to the end, land: the one flight path of `fly` and the demo.

    `on_item(seq)` is called once whenever the current item changes (the demo switches its
    disturbances there). `flight_timeout` is in wall seconds."""
    items = mf.items
    c.mission_upload(items)
    for kind, lst in ((missionfiles.FENCE, mf.fence), (missionfiles.RALLY, mf.rally)):
        if lst:
            c.mission_upload(lst, kind)
    summ = FlightSummary(items_total=len(items))
    # statistics over the airborne part: in the air and above AIRBORNE_M (take-off and
    # touchdown contact transients are not tracking)
    c.listeners.append(lambda m: summ.on_message(m)
                       if c.tm.armed and c.tm.landed_state == MAV.MAV_LANDED_STATE_IN_AIR
                       and c.tm.alt_rel > AIRBORNE_M else None)
    # MAVLink's own MAV_CMD numbering (uint16 ids; not a vehicle limit): the NAV_ commands that
    # move the vehicle are the ids below 80 and 84/85 (VTOL take-off/land); DO_/CONDITION_ ≥ 112.
    first_nav = next((w for w in items if w.command < 80 or w.command in (84, 85)), None)
    c.wait_ready_to_arm(READY_TIMEOUT_S)  # the estimator aligns after a start
    c.arm()
    if first_nav is None or first_nav.command != MAV.MAV_CMD_NAV_TAKEOFF:
        alt = takeoff_alt
        if alt is None and first_nav is not None:
            alt = first_nav.z if first_nav.is_global else -first_nav.z
        c.takeoff(alt if alt and alt > 0 else None)
        c.wait_until(lambda tm: tm.mode == "Hold" or tm.landed_state == MAV.MAV_LANDED_STATE_IN_AIR,
                     60.0, "the take-off")
        c.wait_until(lambda tm: tm.mode == "Hold", 120.0, "the take-off to finish (Hold)")
    c.mission_start()
    bar = Progress(len(items)) if progress else None
    seen = -1
    end = time.monotonic() + flight_timeout
    reached: set[int] = set()
    c.listeners.append(lambda m: reached.add(m.seq) if m.get_type() == "MISSION_ITEM_REACHED" else None)
    landed_seen = False
    max_seq = 0
    try:
        while True:
            if time.monotonic() > end:
                raise FlightError(f"the mission did not finish within {flight_timeout:g} s "
                               f"(at item {c.tm.mission_seq}/{len(items)}, mode {c.tm.mode})")
            c.pump(0.1)
            tm = c.tm
            max_seq = max(max_seq, tm.mission_seq, max(reached, default=-1) + 1)
            if tm.mission_seq != seen:
                seen = tm.mission_seq
                if on_item is not None:
                    on_item(seen)
            if bar is not None:
                err = tm.vectors.get("ERR_POS", (0.0, 0.0, 0.0))
                bar.show(len(reached | set(range(max_seq))), f"item {tm.mission_seq} {tm.mode} t={tm.time_boot_s:.1f} s "
                         f"err={math.sqrt(sum(e * e for e in err)) * 100:.1f} cm")
            done = tm.mission_state == MAV.MISSION_STATE_COMPLETE or len(reached) >= len(items)
            if not tm.armed and tm.landed_state == MAV.MAV_LANDED_STATE_ON_GROUND:
                landed_seen = True
                break
            if done and tm.mode not in ("Land", "Return", "Mission"):
                c.land()  # the mission ended in the air: land here
            elif done and tm.mode == "Mission" and tm.landed_state == MAV.MAV_LANDED_STATE_IN_AIR \
                    and len(reached) >= len(items):
                c.land()
    finally:
        if bar is not None:
            bar.close()
    if not landed_seen:
        c.wait_landed(120.0)
    # done: reported reached, or passed (a later item became current; the vehicle reports no
    # "reached" for a take-off item), or a final land item that ended in touchdown
    completed = reached | set(range(min(max_seq, len(items))))
    if items[-1].command == MAV.MAV_CMD_NAV_LAND and max_seq == len(items) - 1:
        completed.add(len(items) - 1)
    summ.items_reached = len(completed)
    return summ
