"""`sticks`: a short scripted stick input, sent as MANUAL_CONTROL at QGroundControl's rate.

    coax-gcs sticks --script "t=0 pitch=0.5; t=2 pitch=0 yaw=0.3; t=4 yaw=0" [--mode position]

The script is segments ``t=SECONDS key=value ...`` separated by ``;`` (or a file: ``--script
@FILE``, one segment a line, ``#`` comments). Keys: ``roll``, ``pitch``, ``yaw`` in [-1, 1]
(right, forward, clockwise) and ``throttle`` in [0, 1] (0.5 the centre: hold the altitude); a
key keeps its value until a later segment changes it, all centred at first. The sticks are sent
as QGroundControl's joystick sends them (Vehicle::sendJoystickDataThreadSafe: x = pitch·1000,
y = roll·1000, z = throttle·1000, r = yaw·1000, target the vehicle; 25 Hz, its virtual
joystick's 40 ms timer), from the first segment for `--duration` (default: the last segment's
time + 1 s). `--keys` instead reads single keys from the terminal (w/s pitch, a/d roll, q/e yaw
by a quarter, r/f throttle by a tenth, space centres, x ends): a terminal reports no key
release, so a key moves its stick a step and it stays there. With `--mode`, the mode is switched once the sticks flow (PX4 refuses Position and
Altitude without manual input); at the end `--then` (default Hold) is switched to before the
sticks stop, so the RC-loss failsafe (NAV_RCL_ACT) does not act. docs/cli.md "sticks".
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from gcs_tools.cli.common import CliError, open_client
from gcs_tools.client import M as MAV
from gcs_tools.client import mode_id

#: QGroundControl's joystick rate [Hz]
QGC_RATE_HZ = 25.0
KEYS = {"roll": (-1.0, 1.0), "pitch": (-1.0, 1.0), "yaw": (-1.0, 1.0), "throttle": (0.0, 1.0)}


@dataclass(frozen=True)
class StickSegment:
    t: float
    roll: float
    pitch: float
    yaw: float
    throttle: float


def parse_script(text: str) -> list[StickSegment]:
    """The script → its segments (each with every key's value from then on); CliError naming
    the first problem."""
    if text.startswith("@"):
        try:
            text = Path(text[1:]).read_text()
        except OSError as e:
            raise CliError(f"--script {text}: {e.strerror or e}") from None
        parts = [ln.split("#")[0] for ln in text.splitlines()]
    else:
        parts = text.split(";")
    cur = {"roll": 0.0, "pitch": 0.0, "yaw": 0.0, "throttle": 0.5}
    out: list[StickSegment] = []
    for raw in parts:
        words = raw.split()
        if not words:
            continue
        t = None
        for w in words:
            k, eq, v = w.partition("=")
            try:
                val = float(v) if eq else math.nan
            except ValueError:
                val = math.nan
            if not math.isfinite(val):
                raise CliError(f"--script: {w!r} is not key=number")
            if k == "t":
                t = val
            elif k in KEYS:
                lo, hi = KEYS[k]
                if not lo <= val <= hi:
                    raise CliError(f"--script: {k}={val:g} not in [{lo:g}, {hi:g}]")
                cur[k] = val
            else:
                raise CliError(f"--script: unknown key {k!r} (t, {', '.join(KEYS)})")
        if t is None:
            raise CliError(f"--script: segment {raw.strip()!r} has no t=SECONDS")
        if t < 0 or (out and t < out[-1].t):
            raise CliError(f"--script: t={t:g} must be ≥ 0 and not before the previous segment")
        out.append(StickSegment(t, **cur))
    if not out:
        raise CliError("--script is empty")
    return out


def at(segments: list[StickSegment], t: float) -> StickSegment:
    seg = segments[0]
    for s in segments:
        if s.t <= t:
            seg = s
    return seg


#: `--keys`: key → (axis, step); a terminal has no key-up, so a key moves its stick a step
KEY_STEPS = {"w": ("pitch", 0.25), "s": ("pitch", -0.25), "d": ("roll", 0.25), "a": ("roll", -0.25),
             "e": ("yaw", 0.25), "q": ("yaw", -0.25), "r": ("throttle", 0.1), "f": ("throttle", -0.1)}
KEYS_HELP = ("keys: w/s pitch, a/d roll, q/e yaw (a quarter each), r/f throttle (a tenth), "
             "space centre, x end")


def apply_key(seg: StickSegment, key: str, t: float) -> StickSegment | None:
    """The sticks after `key` (None: end); an unknown key changes nothing."""
    if key in ("x", "\x03", "\x04"):
        return None
    if key == " ":
        return StickSegment(t, 0.0, 0.0, 0.0, 0.5)
    if key not in KEY_STEPS:
        return seg
    axis, step = KEY_STEPS[key]
    lo, hi = KEYS[axis]
    vals = {"roll": seg.roll, "pitch": seg.pitch, "yaw": seg.yaw, "throttle": seg.throttle}
    vals[axis] = round(min(max(vals[axis] + step, lo), hi), 6)
    return StickSegment(t, **vals)


def manual_control(target: int, s: StickSegment):
    """The MANUAL_CONTROL QGroundControl sends for these sticks (PX4's scaling)."""
    return MAV.MAVLink_manual_control_message(target, int(round(s.pitch * 1000)), int(round(s.roll * 1000)),
                                              int(round(s.throttle * 1000)), int(round(s.yaw * 1000)), 0)


def cmd_sticks(a) -> int:
    if (a.script is None) == (not a.keys):
        raise CliError("sticks needs either --script or --keys")
    if a.keys:
        if not sys.stdin.isatty():
            raise CliError("--keys needs a terminal on stdin")
        segs = [StickSegment(0.0, 0.0, 0.0, 0.0, 0.5)]
        duration = a.duration if a.duration is not None else math.inf
    else:
        segs = parse_script(a.script)
        duration = a.duration if a.duration is not None else segs[-1].t + 1.0
    if not (duration > 0):  # (--keys without --duration: until x)
        raise CliError(f"--duration must be > 0 s, got {duration:g}")
    if not (1.0 <= a.rate <= 200.0):
        raise CliError(f"--rate must be in [1, 200] Hz, got {a.rate:g}")
    mode = mode_id(a.mode) if a.mode else None
    then = mode_id(a.then) if a.then else None
    with _cbreak(a.keys), open_client(a) as c:
        t0 = time.monotonic()
        nxt = {"t": t0}
        sent = {"n": 0}

        def stream() -> None:
            now = time.monotonic()
            if now >= nxt["t"]:
                nxt["t"] += 1.0 / a.rate
                if nxt["t"] < now:
                    nxt["t"] = now + 1.0 / a.rate
                c.send(manual_control(c.sysid, at(segs, now - t0)))
                sent["n"] += 1

        c.tickers.append(stream)
        c.pump(0.3)  # the sticks flow first: PX4 needs manual input for Position / Altitude
        if mode is not None:
            c.set_mode(mode)
            print(f"mode {mode.value}")
        if a.keys:
            print(KEYS_HELP, flush=True)
            _keys_loop(c, segs, t0, duration)
        else:
            last = None
            while time.monotonic() - t0 < duration:
                c.pump(0.02)
                seg = at(segs, time.monotonic() - t0)
                if seg is not last:
                    last = seg
                    print(_line(seg), flush=True)
        if then is not None:
            c.set_mode(then)
            print(f"mode {then.value}")
        c.tickers.remove(stream)
        print(f"sent {sent['n']} MANUAL_CONTROL in {time.monotonic() - t0:.1f} s")
    return 0


def _line(seg: StickSegment) -> str:
    return f"t={seg.t:g} s: roll {seg.roll:g} pitch {seg.pitch:g} yaw {seg.yaw:g} throttle {seg.throttle:g}"


@contextlib.contextmanager
def _cbreak(on: bool):
    """The terminal in cbreak mode (each key at once, no echo) while `on`, restored after."""
    if not on:
        yield
        return
    import termios
    import tty

    fd = sys.stdin.fileno()
    saved = termios.tcgetattr(fd)
    tty.setcbreak(fd, termios.TCSANOW)  # (TCSAFLUSH would drop keys typed ahead)
    try:
        yield
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)


def _keys_loop(c, segs: list[StickSegment], t0: float, duration: float) -> None:
    """Read single keys until `x` or the duration; each key replaces the one segment the stream
    sends."""
    import select

    fd = sys.stdin.fileno()
    while time.monotonic() - t0 < duration:
        c.pump(0.02)
        if select.select([fd], [], [], 0.0)[0]:
            nxt = apply_key(segs[0], os.read(fd, 1).decode(errors="replace"), 0.0)
            if nxt is None:
                return
            if nxt != segs[0]:
                segs[0] = nxt
                print(_line(nxt)[len("t=0 s: "):], flush=True)
