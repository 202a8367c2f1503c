"""`coax-gcs`: a scriptable ground station for the coaxial SITL (or any MAVLink vehicle that
speaks PX4's mode numbers), over pymavlink.

    coax-gcs [--connect URL] [--sysid N] [--timeout S] [--instance N] COMMAND ...

Defaults: ``--connect udpin:0.0.0.0:14550`` (where the vehicle sends, as QGroundControl
listens), system 1; ``--instance N`` shifts the defaults to SITL instance N (port 14550 + N,
system N + 1, simulator 127.0.0.1:4560 + N). Every command exits 0 on success and 1 with one
line ``coax-gcs: error: ...`` on failure (2 for a usage error); read commands take ``--json``.

Commands: status, watch, arm, disarm, takeoff, land, rtl, hold, mode, goto, mission
{upload,download,clear,start,status}, fly, traj {circle,figure8,helix,line,csv}, param
{list,get,set,save,load}, disturb {force,torque,force-sine,torque-sine,wind,gust,paper,off,
failure,failure-off}, log {list,plot}. ``coax-gcs COMMAND --help`` explains each.

User-facing units: metres, m/s, degrees (yaw clockwise from north, lat/lon); altitudes are
metres above home.
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from gcs_tools import lossy_relay, missionfiles
from gcs_tools.client import (
    MODE_NAMES,
    CommandError,
    GcsError,
    SimComponent,
    Telemetry,
    VehicleClient,
    enum_name,
    mode_id,
)
from gcs_tools.client import M as MAV
from gcs_tools.trajectories import KINDS, TrackingStats, TrajectoryError

PROG = "coax-gcs"
AIRBORNE_M = 0.3  # [m] above home: the flight summary's statistics start above this
GCS_PORT, SIM_PORT = 14550, 4560


class CliError(RuntimeError):
    """A failure to report as one line."""


# ============================================================================================
# output helpers
def _fmt3(v, unit: str = "", nd: int = 2) -> str:
    if v is None:
        return "—"
    return "(" + ", ".join("nan" if math.isnan(x) else f"{x:+.{nd}f}" for x in v) + f"){unit}"


def _print_json(obj) -> None:
    def clean(o):
        if isinstance(o, float) and not math.isfinite(o):
            return None
        if isinstance(o, dict):
            return {k: clean(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        return o

    print(json.dumps(clean(obj), indent=2))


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
        f"position NED  {_fmt3(tm.pos_ned, ' m')}   alt {tm.alt_rel:.2f} m above home",
        f"velocity NED  {_fmt3(tm.vel_ned, ' m/s')}",
        f"attitude      roll {att[0]:+.1f}°  pitch {att[1]:+.1f}°  yaw {att[2]:+.1f}°",
        f"reference NED {_fmt3(tm.ref_pos_ned, ' m')}",
        f"track error   {_fmt3(tm.vectors.get('ERR_POS'), ' m', 3)}",
        f"FTDO ϑ1       {_fmt3(tm.vectors.get('FTDO_TH1'), ' m/s²', 3)}",
        f"FTDO ϑ2       {_fmt3(tm.vectors.get('FTDO_TH2'), ' rad/s²', 3)}",
        f"saturation    {_sat_text(tm.values.get('CTL_SAT'))}",
        f"mission       item {tm.mission_seq}/{tm.mission_total} {d['mission']['state']}",
        f"link          {('%.1f %%' % (100 * ql)) if ql == ql else '—'} received, vehicle-side "
        f"drop {tm.drop_rate_pct:.1f} %, battery {tm.battery_pct} %",
        f"control tick  cpu {tm.values.get('TICK_CPU', math.nan):.3f} ms  late "
        f"{tm.values.get('TICK_LATE', math.nan):.3f} ms  missed "
        f"{int(tm.values.get('TICK_MISS', 0))}",
    ]
    return lines


# ============================================================================================
# flight summary (fly, demo)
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
    first_nav = next((w for w in items if w.command < 80 or w.command in (84, 85)), None)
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
                raise CliError(f"the mission did not finish within {flight_timeout:g} s "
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


# ============================================================================================
# commands
def _client(a: argparse.Namespace) -> VehicleClient:
    key = None
    if getattr(a, "signing_key", None):
        from autopilot.mavlink.signing import SigningError, load_key_file, sign_client

        try:
            key = load_key_file(a.signing_key)
        except SigningError as e:
            raise GcsError(str(e)) from None
    c = VehicleClient(a.connect, a.sysid, timeout=a.timeout)
    if key is not None:
        sign_client(c.mav, key)  # MAVLink 2 signing of everything we send
    c.connect()
    return c


def cmd_status(a) -> int:
    with _client(a) as c:
        tm = c.snapshot(min(a.timeout, 3.0))
        if a.json:
            _print_json(tm.as_dict())
        else:
            print("\n".join(status_lines(tm)))
    return 0


def cmd_watch(a) -> int:
    with _client(a) as c:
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


def cmd_arm(a) -> int:
    with _client(a) as c:
        c.arm(a.force)
        c.wait_until(lambda tm: tm.armed, 5.0, "the heartbeat to show armed")
        print("armed")
    return 0


def cmd_disarm(a) -> int:
    with _client(a) as c:
        c.disarm(a.force)
        c.wait_until(lambda tm: not tm.armed, 5.0, "the heartbeat to show disarmed")
        print("disarmed")
    return 0


def cmd_takeoff(a) -> int:
    if a.alt is not None and not (math.isfinite(a.alt) and 0 < a.alt <= 120):
        raise CliError(f"take-off altitude must be in (0, 120] m above home, got {a.alt}")
    with _client(a) as c:
        if not c.tm.armed:
            c.pump(0.3)
        c.takeoff(a.alt)
        print(f"taking off to {a.alt:g} m" if a.alt else "taking off (default altitude)")
        if a.wait:
            c.wait_until(lambda tm: tm.landed_state == MAV.MAV_LANDED_STATE_IN_AIR
                         and tm.mode == "Hold", a.wait_timeout, "the take-off to finish")
            print(f"airborne at {c.tm.alt_rel:.2f} m, holding")
    return 0


def cmd_land(a) -> int:
    with _client(a) as c:
        c.land()
        print("landing")
        if a.wait:
            c.wait_landed(a.wait_timeout)
            print("landed and disarmed")
    return 0


def cmd_rtl(a) -> int:
    with _client(a) as c:
        c.rtl()
        print("returning to launch")
    return 0


def cmd_hold(a) -> int:
    with _client(a) as c:
        c.hold()
        print("holding")
    return 0


def cmd_mode(a) -> int:
    mode = mode_id(a.name)  # unknown name: error before connecting
    with _client(a) as c:
        c.set_mode(mode)
        c.wait_until(lambda tm: tm.mode == mode.value, 5.0, f"the heartbeat to show {mode.value}")
        print(f"mode {mode.value}")
    return 0


def cmd_goto(a) -> int:
    local = a.north is not None or a.east is not None
    glob_ = a.lat is not None or a.lon is not None
    if local == glob_:
        raise CliError("goto needs either --north/--east (metres from home) or --lat/--lon")
    if glob_ and (a.lat is None or a.lon is None):
        raise CliError("goto: give both --lat and --lon")
    if a.alt is not None and not (0 < a.alt <= 120):
        raise CliError(f"--alt must be in (0, 120] m above home, got {a.alt}")
    yaw = math.radians(a.yaw) if a.yaw is not None else None
    with _client(a) as c:
        if local:
            n, e = a.north or 0.0, a.east or 0.0
            alt = a.alt if a.alt is not None else c.tm.alt_rel
            if not math.isfinite(alt):
                c.pump(0.5)
                alt = c.tm.alt_rel
            c.goto_local(n, e, alt, yaw)
            target_ned = (n, e, -alt)
            print(f"going to {n:g} m north, {e:g} m east, {alt:g} m above home")
        else:
            c.goto_global(a.lat, a.lon, a.alt, yaw)
            target_ned = None
            print(f"going to {a.lat:.7f}, {a.lon:.7f}"
                  + (f", {a.alt:g} m above home" if a.alt is not None else ""))
        if a.wait and target_ned is not None:
            home = c.tm.home_local_ned or (0.0, 0.0, 0.0)
            tgt = (home[0] + target_ned[0], home[1] + target_ned[1], home[2] + target_ned[2])
            c.wait_until(lambda tm: math.dist(tm.pos_ned, tgt) < a.radius
                         and math.hypot(*tm.vel_ned) < 0.2, a.wait_timeout, "the vehicle to arrive")
            print(f"arrived: {_fmt3(c.tm.pos_ned, ' m')} NED")
    return 0


def cmd_mission(a) -> int:
    if a.action == "upload":
        if not a.file:
            raise CliError("mission upload needs a FILE")
        mf = missionfiles.load(a.file)
        with _client(a) as c:
            c.mission_upload(mf.items)
            if mf.fence:
                c.mission_upload(mf.fence, missionfiles.FENCE)
            if mf.rally:
                c.mission_upload(mf.rally, missionfiles.RALLY)
            print(f"uploaded {len(mf.items)} items"
                  + (f", {len(mf.fence)} fence items" if mf.fence else "")
                  + (f", {len(mf.rally)} rally points" if mf.rally else "") + f" from {a.file}")
        return 0
    with _client(a) as c:
        if a.action == "download":
            mf = missionfiles.MissionFile(items=c.mission_download(), home=c.tm.home)
            mf.fence = c.mission_download(missionfiles.FENCE)
            mf.rally = c.mission_download(missionfiles.RALLY)
            if a.file:
                missionfiles.save(mf, a.file)
                print(f"saved {len(mf.items)} items to {a.file}")
            elif a.json:
                _print_json([vars(w) for w in mf.items])
            else:
                for i, w in enumerate(mf.items):
                    print(f"{i:3d} {enum_name('MAV_CMD', w.command, 'MAV_CMD_'):<20} "
                          f"{enum_name('MAV_FRAME', w.frame, 'MAV_FRAME_'):<22} "
                          f"p=({w.param1:g}, {w.param2:g}, {w.param3:g}, {w.param4:g}) "
                          f"x={w.x:.7g} y={w.y:.7g} z={w.z:g}")
        elif a.action == "clear":
            c.mission_clear()
            print("mission cleared")
        elif a.action == "start":
            c.mission_start()
            print("mission started")
        elif a.action == "status":
            c.wait_until(lambda tm: tm.mission_total > 0 or tm.mission_state != 0, 3.0,
                         "MISSION_CURRENT")
            tm = c.tm
            d = {"current": tm.mission_seq, "total": tm.mission_total,
                 "state": enum_name("MISSION_STATE", tm.mission_state, "MISSION_STATE_"),
                 "mode": tm.mode}
            if a.json:
                _print_json(d)
            else:
                print(f"item {d['current']} of {d['total']}, {d['state']}, mode {d['mode']}")
    return 0


def cmd_fly(a) -> int:
    mf = missionfiles.load(a.file)  # a bad file fails before connecting
    with _client(a) as c:
        c.snapshot(2.0)
        if c.tm.armed:
            raise CliError("the vehicle is already armed; fly starts from the ground")
        summ = fly_mission(c, mf, takeoff_alt=a.alt, flight_timeout=a.flight_timeout,
                           progress=not a.json)
        if a.json:
            _print_json(summ.as_dict())
        else:
            print(summ.table())
    return 0


def cmd_traj(a) -> int:
    from gcs_tools import trajectories as tr

    if a.rate < 20:
        raise CliError(f"--rate must be ≥ 20 Hz, got {a.rate:g}")
    if a.kind == "csv" and not a.file:
        raise CliError("traj csv needs a FILE")
    with _client(a) as c:
        c.snapshot(2.0)
        tm = c.tm
        if not tm.armed or tm.landed_state != MAV.MAV_LANDED_STATE_IN_AIR:
            raise CliError("the vehicle must be flying (coax-gcs takeoff --wait first)")
        start, yaw = tm.pos_ned, tm.attitude[2]
        try:
            if a.kind == "line":
                end = (a.north if a.north is not None else start[0],
                       a.east if a.east is not None else start[1],
                       -a.alt if a.alt is not None else start[2])
                traj = tr.line(start, end, yaw, a.speed, a.duration)
            elif a.kind == "csv":
                traj = tr.from_csv(a.file, start if a.relative else None)
            else:
                traj = tr.curve(a.kind, start, yaw, a.radius, a.period,
                                a.duration if a.duration else a.period,
                                a.climb if a.kind == "helix" else 0.0)
        except TrajectoryError as e:
            raise CliError(str(e)) from None
        from gcs_tools import traj_limits as tl

        too_much = tl.refusal(traj.name, tl.excesses(tl.PathDemand.of(traj), tl.read_envelope(c)))
        if too_much is not None and not a.force:
            raise CliError(too_much)
        tracking = tr.PathTracking(traj, along_path=too_much is not None)
        stats = tracking.stats
        clock = _VehicleClock(c)
        # The setpoint stream is a ticker of the client, so it keeps flowing while a command
        # waits for its ack. Its wall rate follows the SITL's speed: the vehicle's offboard
        # timeout (COM_OF_LOSS_T) counts simulated time.
        cur = {"sp": traj.sample(0.0), "next": 0.0}

        def stream() -> None:
            now = time.monotonic()
            if now >= cur["next"]:
                cur["next"] = now + 1.0 / (a.rate * max(1.0, min(clock.speed, 30.0)))
                sp = cur["sp"]
                c.send_setpoint(sp.pos, sp.vel, sp.acc, sp.yaw)

        c.tickers.append(stream)
        c.pump(0.5)  # stream before switching, as PX4 requires
        c.set_mode("Offboard")
        c.wait_until(lambda tm: tm.mode == "Offboard", 3.0, "the heartbeat to show Offboard")
        t0 = clock.now()
        last_print = -1.0

        def track(m) -> None:
            if m.get_type() == "LOCAL_POSITION_NED" and m.get_srcComponent() == c.compid:
                tracking.add(m.time_boot_ms * 1e-3 - t0, (m.x, m.y, m.z))

        c.listeners.append(track)
        end = traj.sample(traj.duration)
        while True:
            t = clock.now() - t0
            if t > traj.duration and (too_much is None or t > 3.0 * traj.duration + 10.0 or (
                    math.dist(c.tm.pos_ned, end.pos) < 0.1 and math.hypot(*c.tm.vel_ned) < 0.1)):
                break  # a slowed stream (--force) runs late: its end is held until reached
            cur["sp"] = sp = traj.sample(t)
            c.pump(0.01)
            if c.tm.mode != "Offboard":
                raise CliError(f"the vehicle left Offboard (now {c.tm.mode}) at t={t:.1f} s")
            if not a.json and t - last_print >= 1.0 and stats.n:
                last_print = t
                r = stats.rms_axes
                print(f"t={t:5.1f} s  ref {_fmt3(sp.pos)} m  RMS so far N/E/D "
                      f"{r[0] * 100:.1f}/{r[1] * 100:.1f}/{r[2] * 100:.1f} cm  3-D "
                      f"{stats.rms3 * 100:.1f} cm", flush=True)
        c.hold()
        c.tickers.remove(stream)
        r = stats.rms_axes
        res = {"trajectory": traj.name, "duration_s": traj.duration, "samples": stats.n,
               "rms_m": list(r), "rms3_m": stats.rms3, "max_m": stats.max3,
               "lead_in_s": traj.lead_in, "slowed": too_much is not None,
               "flown_s": clock.now() - t0}
        if a.json:
            _print_json(res)
        else:
            print(f"{traj.name}: {traj.duration:.1f} s, tracking RMS N/E/D {r[0] * 100:.1f}/"
                  f"{r[1] * 100:.1f}/{r[2] * 100:.1f} cm, 3-D {stats.rms3 * 100:.1f} cm, max "
                  f"{stats.max3 * 100:.1f} cm ({stats.n} samples); holding")
    return 0


class _VehicleClock:
    """The vehicle's (simulated) time, extrapolated between LOCAL_POSITION_NED messages with the
    measured speed factor, so a trajectory plays on the vehicle's clock at any SITL speed."""

    def __init__(self, c: VehicleClient) -> None:
        self.c = c
        self.ref: tuple[float, float] | None = None  # (vehicle t, wall) of the last sample
        self.speed = 1.0
        c.listeners.append(self._on)
        c.wait_until(lambda tm: self.ref is not None, 3.0, "LOCAL_POSITION_NED")

    def _on(self, m) -> None:
        if m.get_type() != "LOCAL_POSITION_NED":
            return
        t, w = m.time_boot_ms * 1e-3, time.monotonic()
        if self.ref is not None and w - self.ref[1] > 0.02 and t > self.ref[0]:
            inst = (t - self.ref[0]) / (w - self.ref[1])
            self.speed = 0.8 * self.speed + 0.2 * inst
        self.ref = (t, w)

    def now(self) -> float:
        assert self.ref is not None
        t, w = self.ref
        return t + min(time.monotonic() - w, 0.5) * self.speed


# ------------------------------------------------------------------ parameters
def _param_file_read(path: str) -> list[tuple[int, str, float]]:
    """QGC (``sysid compid NAME VALUE TYPE``, tab-separated) or MAVProxy (``NAME VALUE``) lines."""
    try:
        with open(path, encoding="utf-8") as fh:
            lines = fh.read().splitlines()
    except OSError as e:
        raise CliError(f"{path}: cannot read: {e.strerror}") from None
    out = []
    for n, line in enumerate(lines, start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        f = s.split("\t") if "\t" in s else s.replace(",", " ").split()
        if len(f) == 5:
            name, val = f[2], f[3]
        elif len(f) == 2:
            name, val = f
        else:
            raise CliError(f"{path}: line {n}: expected 'NAME VALUE' (MAVProxy) or "
                           "'SYSID COMPID NAME VALUE TYPE' (QGroundControl)")
        try:
            v = float(val)
        except ValueError:
            raise CliError(f"{path}: line {n}: {name}: value {val!r} is not a number") from None
        if not math.isfinite(v):
            raise CliError(f"{path}: line {n}: {name}: value {val!r} is not finite")
        out.append((n, name.strip().upper(), v))
    if not out:
        raise CliError(f"{path}: no parameters in the file")
    return out


def _param_file_write(path: str, params: dict[str, float], fmt: str, sysid: int) -> None:
    if fmt == "qgc":
        text = [f"# Onboard parameters for Vehicle {sysid}", "#",
                "# # Vehicle-Id Component-Id Name Value Type"]
        text += [f"{sysid}\t1\t{k}\t{v!r}\t{MAV.MAV_PARAM_TYPE_REAL32}" for k, v in params.items()]
    else:
        text = [f"{k:<16} {v!r}" for k, v in params.items()]
    tmp = path + ".tmp"
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write("\n".join(text) + "\n")
        os.replace(tmp, path)
    except OSError as e:
        raise CliError(f"{path}: cannot write: {e.strerror}") from None


def cmd_param(a) -> int:
    if a.action == "load":
        if not a.name:
            raise CliError("param load needs a FILE")
        entries = _param_file_read(a.name)  # a bad file fails before connecting
    with _client(a) as c:
        if a.action == "list":
            ps = c.param_list()
            if a.name:
                pat = a.name.upper()
                ps = {k: v for k, v in ps.items() if pat in k}
            if a.json:
                _print_json(ps)
            else:
                for k, v in ps.items():
                    print(f"{k:<16} {v:.9g}")
        elif a.action == "get":
            if not a.name:
                raise CliError("param get needs a NAME")
            v = c.param_get(a.name)
            if a.json:
                _print_json({a.name.upper(): v})
            else:
                print(f"{a.name.upper()} = {v:.9g}")
        elif a.action == "set":
            if not a.name or a.value is None:
                raise CliError("param set needs NAME VALUE")
            try:
                val = float(a.value)
            except ValueError:
                raise CliError(f"param set {a.name}: {a.value!r} is not a number") from None
            got = c.param_set(a.name, val)
            print(f"{a.name.upper()} = {got:.9g}")
        elif a.action == "save":
            if not a.name:
                raise CliError("param save needs a FILE")
            ps = c.param_list()
            _param_file_write(a.name, ps, a.format, c.sysid)
            print(f"saved {len(ps)} parameters to {a.name} ({a.format} format)")
        elif a.action == "load":
            known = c.param_list()
            changed = 0
            for n, name, v in entries:
                if name not in known:
                    raise CliError(f"{a.name}: line {n}: {name}: no such parameter on the vehicle")
                if abs(known[name] - v) <= 1e-6 * max(1.0, abs(v)):
                    continue
                try:
                    c.param_set(name, v)
                except GcsError as e:
                    raise CliError(f"{a.name}: line {n}: {e}") from None
                changed += 1
            print(f"loaded {len(entries)} parameters from {a.name} ({changed} changed)")
    return 0


# ------------------------------------------------------------------ disturbances
def _sim(a) -> SimComponent:
    host, _, port = a.sim.rpartition(":")
    try:
        return SimComponent(host or "127.0.0.1", int(port), a.sysid)
    except ValueError:
        raise CliError(f"--sim {a.sim!r}: expected HOST:PORT") from None


PAPER_F = (1.0, -1.0, -1.0)  # spec §5.1 F̄ext amplitudes, NWU (1, 1, 1) in NED signs
PAPER_G = (0.3, -0.3, -0.5)  # Γ̄ext amplitudes (0.3, 0.3, 0.5), FRD signs


#: `disturb failure TYPE` → the command's param1 (vehicle_sim.failure_command)
FAILURE_TYPES = {"rotor": 1, "servo-stuck": 2, "servo-slow": 3, "dropout": 4, "frozen": 5,
                 "bias": 6, "noise": 7}
FAILURE_CHANNELS = (("pos", 1, 1.0), ("vel", 2, 1.0), ("euler", 3, math.pi / 180.0),
                    ("rates", 4, math.pi / 180.0))  # --flag, param2, CLI unit → SI (deg → rad)


def failure_sends(a) -> list[tuple]:
    """`disturb failure TYPE` / `failure-off [WHICH]` → "inject failure" param1..param7 tuples
    (one per measurement channel for bias and noise). Raises CliError on bad input."""
    nan = math.nan
    delay = a.delay if a.delay is not None else nan
    dur = a.duration if a.duration is not None else nan
    if a.kind == "failure-off":
        return [(0, *_failure_selector(a.which), nan, nan, nan, nan)]
    if a.which not in FAILURE_TYPES:
        got = f" {a.which!r}" if a.which else ""
        raise CliError(f"disturb failure needs a TYPE{got}: one of {', '.join(FAILURE_TYPES)}")
    k = FAILURE_TYPES[a.which]
    if a.which == "rotor":
        if a.efficiency is None:
            raise CliError("disturb failure rotor needs --efficiency E (0..1: thrust and drag × E)")
        rotor = {"1": 1, "2": 2, "both": 0}[a.rotor]
        return [(k, rotor, a.efficiency, nan, nan, delay, dur)]
    axis = {"cx": 1, "cy": 2, "both": 0}[a.axis]
    if a.which == "servo-stuck":
        ang = math.radians(a.angle) if a.angle is not None else nan
        return [(k, axis, ang, nan, nan, delay, dur)]
    if a.which == "servo-slow":
        if a.rate_max is None and a.tau is None:
            raise CliError("disturb failure servo-slow needs --rate-max DEG/S and/or --tau S")
        rate = math.radians(a.rate_max) if a.rate_max is not None else nan
        return [(k, axis, rate, a.tau if a.tau is not None else nan, nan, delay, dur)]
    if a.which in ("dropout", "frozen"):
        return [(k, nan, nan, nan, nan, delay, dur)]
    sends = []
    for flag, ch, unit in FAILURE_CHANNELS:
        v = getattr(a, flag)
        if v is not None:
            sends.append((k, ch, *(unit * x for x in v), delay, dur))
    if not sends:
        raise CliError(f"disturb failure {a.which} needs --pos, --vel, --euler and/or --rates")
    return sends


def _failure_selector(which: str | None) -> tuple[float, float]:
    """failure-off WHICH → (param2 number, param3 type): ``#N``/``N``/``TYPE#N`` one failure,
    a TYPE (CLI or simulator name) all of that type, nothing or ``all`` every failure."""
    from vehicle_sim.failure_command import TYPE_OF_KIND

    nan = math.nan
    if which is None or which == "all":
        return nan, nan
    head, _, num = which.rpartition("#")
    if num.isdigit() and (not head or head in TYPE_OF_KIND):
        return float(num), nan
    if which.isdigit():
        return float(which), nan
    if which in FAILURE_TYPES:
        return nan, float(FAILURE_TYPES[which])
    if which in TYPE_OF_KIND[1:]:
        return nan, float(TYPE_OF_KIND.index(which))
    raise CliError(f"disturb failure-off {which!r}: expected #N (the number the simulator "
                   f"gave), a TYPE ({', '.join(FAILURE_TYPES)}) or nothing for all")


def cmd_disturb(a) -> int:
    from vehicle_sim import injection as inj

    nan = math.nan
    if a.kind in ("failure", "failure-off"):
        sends = failure_sends(a)
        sim = _sim(a)
        try:
            for s in sends:
                print(sim.failure(*s) or "accepted")
        finally:
            sim.close()
        return 0
    if a.which is not None:
        raise CliError(f"disturb {a.kind} takes no TYPE argument (got {a.which!r})")
    dur = a.duration if a.duration is not None else nan
    delay = a.delay if a.delay is not None else nan
    sends: list[tuple] = []
    k = a.kind
    if k in ("force", "force-sine"):
        v = (a.north, a.east, a.down)
        sends.append((inj.FORCE_STEP if k == "force" else inj.FORCE_SINE, *v,
                      a.freq if k == "force-sine" else nan, dur, delay))
    elif k in ("torque", "torque-sine"):
        v = (a.roll, a.pitch, a.yaw)
        sends.append((inj.TORQUE_STEP if k == "torque" else inj.TORQUE_SINE, *v,
                      a.freq if k == "torque-sine" else nan, dur, delay))
    elif k == "wind":
        # meteorological: wind FROM `direction` blows towards direction + 180°
        d = math.radians(a.direction)
        v = (-a.speed * math.cos(d), -a.speed * math.sin(d), -a.up)
        sends.append((inj.WIND, *v, nan, dur, delay))
    elif k == "gust":
        sz = a.sigma_z if a.sigma_z is not None else 0.3 * a.sigma
        sends.append((inj.GUST, a.sigma, a.sigma, sz, a.length, dur, delay))
    elif k == "paper":
        if not a.moment_only:
            sends.append((inj.PAPER_FORCE, *(a.scale * x for x in PAPER_F), a.omega, dur, delay))
        if not a.force_only:
            sends.append((inj.PAPER_MOMENT, *(a.scale * x for x in PAPER_G), a.omega, dur, delay))
    elif k == "off":
        sends.append((inj.OFF, 1.0 if a.all else 0.0, 0.0, 0.0, nan, nan, nan))
    sim = _sim(a)
    try:
        for s in sends:
            text = sim.disturb(*s)
            print(text or "accepted")
    finally:
        sim.close()
    return 0


# ------------------------------------------------------------------ logs
def cmd_log(a) -> int:
    if a.action == "list":
        files = sorted(glob.glob(os.path.join(a.dir, "*.csv")) + glob.glob(os.path.join(a.dir, "*.tlog")),
                       key=os.path.getmtime)
        rows = []
        for f in files:
            d = {"file": f, "bytes": os.path.getsize(f),
                 "modified": time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(os.path.getmtime(f)))}
            if f.endswith(".csv"):
                d["duration_s"] = _csv_duration(f)
            rows.append(d)
        if a.json:
            _print_json(rows)
        elif not rows:
            print(f"no flight logs in {a.dir}")
        else:
            for d in rows:
                dur = f"{d['duration_s']:8.1f} s" if d.get("duration_s") is not None else " " * 10
                print(f"{d['modified']}  {d['bytes']:>10d} B  {dur}  {d['file']}")
        return 0
    if not a.file:
        raise CliError("log plot needs a FILE (a flight's .csv)")
    if not os.path.isfile(a.file):
        raise CliError(f"{a.file}: no such file")
    from gcs_tools.plots import plot_flight_log

    out = a.out or os.path.splitext(a.file)[0] + "_plots"
    try:
        paths = plot_flight_log(a.file, out)
    except (ValueError, KeyError) as e:
        raise CliError(f"{a.file}: cannot plot: {e}") from None
    for p in paths:
        print(p)
    return 0


def _csv_duration(path: str) -> float | None:
    try:
        with open(path, "rb") as fh:
            head = fh.readline()
            fh.seek(0, os.SEEK_END)
            size = fh.tell()
            fh.seek(max(0, size - 4096))
            tail = fh.read().splitlines()
        first_line = None
        with open(path, "rb") as fh:
            fh.readline()
            first_line = fh.readline()
        if not tail or not first_line or head.split(b",")[0].strip() != b"t":
            return None
        return float(tail[-1].split(b",")[0]) - float(first_line.split(b",")[0])
    except (OSError, ValueError, IndexError):
        return None


# ============================================================================================
# parser
def _common(p: argparse.ArgumentParser, suppress: bool) -> None:
    d = argparse.SUPPRESS if suppress else None
    p.add_argument("--connect", default=d if suppress else None,
                   help="MAVLink connection (default udpin:0.0.0.0:14550 + instance)")
    p.add_argument("--sysid", type=int, default=d if suppress else None,
                   help="vehicle system id (default 1 + instance)")
    p.add_argument("--timeout", type=float, default=d if suppress else 10.0,
                   help="seconds to wait for the vehicle (default 10)")
    p.add_argument("--instance", type=int, default=d if suppress else 0,
                   help="SITL instance N: port 14550+N, system N+1, simulator 4560+N")
    p.add_argument("--sim", default=d if suppress else None,
                   help="simulator HOST:PORT for disturb (default 127.0.0.1:4560 + instance)")
    p.add_argument("--signing-key", default=d if suppress else None, metavar="FILE",
                   help="sign every message with this MAVLink 2 key file (64 hex digits or a "
                        "passphrase, as coax-autopilot --signing-key)")


def cmd_relay(a) -> int:
    return lossy_relay.run(a)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="\n".join(__doc__.split("\n")[5:]))
    _common(p, False)
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)

    def add(name: str, fn, help_: str, json_: bool = False) -> argparse.ArgumentParser:
        sp = sub.add_parser(name, help=help_, description=help_)
        _common(sp, True)
        if json_:
            sp.add_argument("--json", action="store_true", help="machine-readable output")
        sp.set_defaults(fn=fn, json=False) if not json_ else sp.set_defaults(fn=fn)
        return sp

    add("status", cmd_status, "one-shot vehicle status", True)
    sp = add("watch", cmd_watch, "live, refreshing status view (Ctrl-C to stop)", True)
    sp.add_argument("--rate", type=float, default=2.0, help="refreshes per second (default 2)")
    sp.add_argument("--count", type=int, default=0, help="stop after N refreshes (0 = never)")
    for name, fn, h in (("arm", cmd_arm, "arm the motors"), ("disarm", cmd_disarm, "disarm")):
        sp = add(name, fn, h)
        sp.add_argument("--force", action="store_true", help="skip the vehicle's checks (21196)")
    sp = add("takeoff", cmd_takeoff, "take off to ALT metres above home (vehicle default if omitted)")
    sp.add_argument("alt", type=float, nargs="?", default=None)
    sp.add_argument("--wait", action="store_true", help="wait until airborne and holding")
    sp.add_argument("--wait-timeout", type=float, default=120.0)
    sp = add("land", cmd_land, "land where it is")
    sp.add_argument("--wait", action="store_true", help="wait until landed and disarmed")
    sp.add_argument("--wait-timeout", type=float, default=180.0)
    add("rtl", cmd_rtl, "return to launch and land")
    add("hold", cmd_hold, "hold position (Hold mode)")
    sp = add("mode", cmd_mode, f"switch flight mode ({', '.join(MODE_NAMES)})")
    sp.add_argument("name")
    sp = add("goto", cmd_goto, "fly to a point: --north/--east (m from home) or --lat/--lon")
    for k in ("north", "east", "lat", "lon", "alt", "yaw"):
        sp.add_argument(f"--{k}", type=float, default=None,
                        help={"alt": "metres above home", "yaw": "degrees clockwise from north"}.get(k))
    sp.add_argument("--wait", action="store_true", help="wait until arrived (local goto)")
    sp.add_argument("--radius", type=float, default=0.15, help="arrival radius [m] for --wait")
    sp.add_argument("--wait-timeout", type=float, default=120.0)
    sp = add("mission", cmd_mission, "mission upload FILE | download [FILE] | clear | start | status",
             True)
    sp.add_argument("action", choices=("upload", "download", "clear", "start", "status"))
    sp.add_argument("file", nargs="?", default=None)
    sp = add("fly", cmd_fly, "upload FILE, arm, take off, fly it to the end, land, summarise", True)
    sp.add_argument("file")
    sp.add_argument("--alt", type=float, default=None, help="take-off altitude if the mission has no take-off item")
    sp.add_argument("--flight-timeout", type=float, default=600.0, help="wall seconds (default 600)")
    sp = add("traj", cmd_traj, "stream an Offboard trajectory with feed-forward, then hold", True)
    sp.add_argument("kind", choices=KINDS)
    sp.add_argument("file", nargs="?", default=None, help="CSV file for `traj csv`")
    sp.add_argument("--radius", type=float, default=1.0, help="[m] (circle, figure8, helix)")
    sp.add_argument("--period", type=float, default=10.0, help="[s] one lap (default 10)")
    sp.add_argument("--climb", type=float, default=0.1, help="helix climb rate [m/s] (up)")
    sp.add_argument("--duration", type=float, default=None,
                    help="[s] streaming time (default one period; line: until arrival)")
    sp.add_argument("--north", type=float, default=None, help="line end [m from home]")
    sp.add_argument("--east", type=float, default=None)
    sp.add_argument("--alt", type=float, default=None, help="line end altitude [m above home]")
    sp.add_argument("--speed", type=float, default=1.0, help="line speed [m/s]")
    sp.add_argument("--relative", action="store_true", help="csv: start the path where the vehicle is")
    sp.add_argument("--rate", type=float, default=30.0, help="setpoints per second (≥ 20)")
    sp.add_argument("--force", action="store_true", help="fly a path past the vehicle's limits "
                    "anyway: the vehicle slows it along the path (error = distance to the path)")
    sp = add("param", cmd_param, "param list [PATTERN] | get NAME | set NAME VALUE | save FILE | "
             "load FILE", True)
    sp.add_argument("action", choices=("list", "get", "set", "save", "load"))
    sp.add_argument("name", nargs="?", default=None)
    sp.add_argument("value", nargs="?", default=None)
    sp.add_argument("--format", choices=("qgc", "mavproxy"), default="qgc",
                    help="param save file format (load detects it)")
    sp = add("disturb", cmd_disturb, "inject a disturbance or a failure into the running "
             "simulation (failure TYPE; failure-off [#N|TYPE])")
    sp.add_argument("kind", choices=("force", "torque", "force-sine", "torque-sine", "wind", "gust",
                                     "paper", "off", "failure", "failure-off"))
    sp.add_argument("which", nargs="?", default=None, metavar="TYPE",
                    help=f"failure: {', '.join(FAILURE_TYPES)}; failure-off: #N, a TYPE, or "
                    "nothing for all")
    for k, h in (("north", "force [N] world NED (force, force-sine amplitude)"), ("east", None),
                 ("down", None), ("roll", "torque [N·m] body FRD (torque, torque-sine)"),
                 ("pitch", None), ("yaw", None)):
        sp.add_argument(f"--{k}", type=float, default=0.0, help=h)
    sp.add_argument("--freq", type=float, default=0.5, help="sine frequency [Hz] (default 0.5)")
    sp.add_argument("--speed", type=float, default=3.0, help="wind speed [m/s] (default 3)")
    sp.add_argument("--direction", type=float, default=0.0,
                    help="wind FROM this direction [deg clockwise from north] (default 0)")
    sp.add_argument("--up", type=float, default=0.0, help="vertical air velocity [m/s] (wind)")
    sp.add_argument("--sigma", type=float, default=1.0, help="gust σ [m/s] horizontal (default 1)")
    sp.add_argument("--sigma-z", type=float, default=None, help="gust σ vertical (default 0.3 σ)")
    sp.add_argument("--length", type=float, default=50.0, help="gust length scale [m] (default 50)")
    sp.add_argument("--scale", type=float, default=1.0, help="paper: amplitude scale (default 1)")
    sp.add_argument("--omega", type=float, default=0.1, help="paper: ω [rad/s] (default 0.1)")
    sp.add_argument("--force-only", action="store_true", help="paper: the force profile only")
    sp.add_argument("--moment-only", action="store_true", help="paper: the moment profile only")
    sp.add_argument("--duration", type=float, default=None, help="[s] (default: until off)")
    sp.add_argument("--delay", type=float, default=None, help="[s] simulated delay before it starts")
    sp.add_argument("--all", action="store_true", help="off: also the scenario's own schedule")
    sp.add_argument("--rotor", choices=("1", "2", "both"), default="both",
                    help="failure rotor: 1 upper, 2 lower, both (default)")
    sp.add_argument("--efficiency", type=float, default=None,
                    help="failure rotor: thrust and drag torque × E, 0..1")
    sp.add_argument("--axis", choices=("cx", "cy", "both"), default="both",
                    help="failure servo-stuck/servo-slow: swashplate axis (default both)")
    sp.add_argument("--angle", type=float, default=None,
                    help="failure servo-stuck: stuck at this δ [deg] (default: where it is)")
    sp.add_argument("--rate-max", type=float, default=None,
                    help="failure servo-slow: rate limit [deg/s]")
    sp.add_argument("--tau", type=float, default=None, help="failure servo-slow: lag [s]")
    for k, h in (("pos", "N E D [m]"), ("vel", "N E D [m/s]"), ("euler", "ROLL PITCH YAW [deg]"),
                 ("rates", "P Q R [deg/s] (FRD)")):
        sp.add_argument(f"--{k}", type=float, nargs=3, default=None, metavar=("X", "Y", "Z"),
                        help=f"failure bias/noise: {k} channel, {h}; bias: the offset, noise: σ")
    sp = add("relay", cmd_relay, "a seeded lossy UDP relay between a ground station and the "
             "vehicle (drops, duplicates, reorders, delays; see gcs_tools.lossy_relay)")
    lossy_relay.add_arguments(sp)
    sp = add("log", cmd_log, "log list [--dir DIR] | log plot FILE [--out DIR]", True)
    sp.add_argument("action", choices=("list", "plot"))
    sp.add_argument("file", nargs="?", default=None)
    sp.add_argument("--dir", default="./logs", help="flight logs directory (default ./logs)")
    sp.add_argument("--out", default=None, help="figures directory (default FILE_plots/)")
    return p


def _resolve(a: argparse.Namespace) -> None:
    n = a.instance
    if not 0 <= n <= 99:
        raise CliError(f"--instance must be in [0, 99], got {n}")
    if a.connect is None:
        a.connect = f"udpin:0.0.0.0:{GCS_PORT + n}"
    if a.sysid is None:
        a.sysid = 1 + n
    if a.sim is None:
        a.sim = f"127.0.0.1:{SIM_PORT + n}"
    if not 1 <= a.sysid <= 255:
        raise CliError(f"--sysid must be in [1, 255], got {a.sysid}")
    if not (a.timeout > 0):
        raise CliError(f"--timeout must be > 0, got {a.timeout}")


def main(argv: list[str] | None = None) -> int:
    import logging

    logging.basicConfig(level=logging.WARNING, format=f"{PROG}: %(message)s")
    args = build_parser().parse_args(argv)
    try:
        _resolve(args)
        return args.fn(args)
    except (CliError, GcsError, CommandError, missionfiles.MissionFileError,
            TrajectoryError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `coax-gcs ... | head`: the reader left; not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
