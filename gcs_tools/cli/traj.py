"""`traj {circle,figure8,helix,line,csv}`: stream an Offboard trajectory, then hold."""

from __future__ import annotations

import math
import time

from gcs_tools.cli.common import CliError, fmt3, open_client, print_json
from gcs_tools.client import M as MAV
from gcs_tools.client import VehicleClient
from gcs_tools.tracking import TrajectoryError


def cmd_traj(a) -> int:
    from gcs_tools import trajectories as tr

    if a.rate < 20:
        raise CliError(f"--rate must be ≥ 20 Hz, got {a.rate:g}")
    if a.kind == "csv" and not a.file:
        raise CliError("traj csv needs a FILE")
    with open_client(a) as c:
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
                print(f"t={t:5.1f} s  ref {fmt3(sp.pos)} m  RMS so far N/E/D "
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
            print_json(res)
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
