"""Fuzz over both MAVLink ports (GCS and API link) while the vehicle hovers: random bytes,
truncated and bit-flipped frames, and valid frames of every handled message with NaN, ±inf and
extreme fields. No exception escapes (the loop thread lives, no handler raised), the bad input is
counted, and the hover holds within 0.3 m.

Left out on purpose: commands whose every parameter is optional (NAV_LAND, NAV_RETURN_TO_LAUNCH,
DO_PAUSE_CONTINUE): with NaN parameters they are valid requests, not bad input, and the vehicle
would rightly obey them. SETUP_SIGNING goes to the broadcast system (0) so it is parsed and
handled but installs no key.
"""

from __future__ import annotations

import logging
import math
import random
import time

import pytest
from support.mavlink_harness import GcsClient, M, Vehicle

SEED = 2026
FUZZ_SIM_S = 20.0  # the fuzz lasts this long in simulated time (the hover under attack)
FUZZ_WALL_CAP_S = 300.0  # generous: a loaded machine slows the vehicle, this only ends a hang
EXCLUDED_COMMANDS = {M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, M.MAV_CMD_DO_PAUSE_CONTINUE}
FLOATS = (math.nan, math.inf, -math.inf, 3.4e38, -3.4e38, 1e-45, -0.0)
INT_RANGES = {"b": (-128, 127), "B": (0, 255), "h": (-32768, 32767), "H": (0, 65535),
              "i": (-2**31, 2**31 - 1), "I": (0, 2**32 - 1), "q": (-2**63, 2**63 - 1),
              "Q": (0, 2**64 - 1)}


def _value(rng: random.Random, fmt: str, length: int):
    if fmt == "s":
        return bytes(rng.randrange(256) for _ in range(max(length, 1)))
    if fmt in ("f", "d"):
        one = lambda: rng.choice(FLOATS)  # noqa: E731
    else:
        lo, hi = INT_RANGES[fmt]
        one = lambda: rng.choice((lo, hi, 0, rng.randint(lo, hi)))  # noqa: E731
    return [one() for _ in range(length)] if length > 1 else one()


def extreme_message(rng: random.Random, cls, commands: list[int]):
    """A valid frame of ``cls`` with every field extreme; targets aimed at the vehicle."""
    args = []
    for name, ftype in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        n = cls.array_lengths[cls.ordered_fieldnames.index(name)] or 1
        base = ftype
        fmt = {"float": "f", "double": "d", "int8_t": "b", "uint8_t": "B", "int16_t": "h",
               "uint16_t": "H", "int32_t": "i", "uint32_t": "I", "int64_t": "q", "uint64_t": "Q",
               "char": "s", "uint8_t_mavlink_version": "B"}[base]
        if name == "target_system":
            v = 0 if cls.msgname == "SETUP_SIGNING" else 1
        elif name == "target_component":
            v = 1
        elif name == "command":
            v = rng.choice(commands)
        else:
            v = _value(rng, fmt, n)
            if base == "char":
                v = v[:n]
        args.append(v)
    return cls(*args)


def _classes(names):
    out = []
    for cls in M.mavlink_map.values():
        if cls.msgname in names:
            out.append(cls)
    return out


@pytest.mark.slow
def test_fuzz_both_ports_while_hovering(tmp_path, caplog):
    caplog.set_level(logging.ERROR)
    rng = random.Random(SEED)
    gcs, api, ctl = GcsClient(), GcsClient(sysid=245), GcsClient(sysid=250)
    v = Vehicle(tmp_path, [gcs.addr, api.addr]).start()
    for c, port in zip((gcs, api), v.ports, strict=True):
        c.vehicle = ("127.0.0.1", port)
    ctl.vehicle = gcs.vehicle
    try:
        with v.lock:
            v.parts.registry.set("COM_DISARM_PRFLT", -1.0)
        ctl.heartbeat()
        assert ctl.recv("HEARTBEAT", 30) is not None
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end:
            ctl.heartbeat()
            ack = ctl.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout=0.5)
            if ack is not None and ack.result == M.MAV_RESULT_ACCEPTED:
                break
        else:
            raise AssertionError("not armed in 60 s")
        assert ctl.command_long(M.MAV_CMD_NAV_TAKEOFF, *([math.nan] * 6), 2.0).result == M.MAV_RESULT_ACCEPTED
        # wait for a settled hover (heartbeats keep the GCS-loss failsafe quiet)
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end:
            ctl.heartbeat()
            ctl.collect("HEARTBEAT", 0.1)
            if v.sim.t > 8 and abs(v.sim.pos[2] - 2.0) < 0.05 and math.hypot(*v.sim.vel) < 0.05:
                break
        else:
            raise AssertionError(f"no hover: pos {v.sim.pos}")
        hover = v.sim.pos
        t_fuzz0 = v.sim.t
        errors0 = v.services.stats.handler_errors

        commands = [c for c in v.services.commands.supported() if c not in EXCLUDED_COMMANDS]
        commands += [0, 65535, 31000]  # unknown ones
        handled = sorted(set(v.services.handlers) - {"HEARTBEAT"}) + ["HEARTBEAT"]
        classes = _classes(handled)
        in_dialect = {c.msgname for c in M.mavlink_map.values()}
        assert len(classes) == len([n for n in handled if n in in_dialect]) >= 20
        valid_frames = []
        for _ in range(6):
            for cls in classes:
                m = extreme_message(rng, cls, commands)
                if cls.msgname == "PARAM_SET":  # only non-finite values (finite ones may be legal)
                    m.param_value = rng.choice((math.nan, math.inf, -math.inf))
                    m.param_id = rng.choice(v.parts.registry.names()).encode()
                valid_frames.append(m)
        worst = 0.0
        sent = {"random": 0, "truncated": 0, "bitflip": 0, "extreme": 0}
        wall_cap = time.monotonic() + FUZZ_WALL_CAP_S
        k = 0
        # until the vehicle has flown FUZZ_SIM_S under fuzz: on a loaded machine the loop runs
        # slower, the fuzz lasts longer in wall time, and the hover is judged on as much flight
        while v.sim.t - t_fuzz0 < FUZZ_SIM_S:
            assert time.monotonic() < wall_cap, (
                f"the vehicle flew only {v.sim.t - t_fuzz0:.1f} of {FUZZ_SIM_S:g} simulated "
                f"seconds in {FUZZ_WALL_CAP_S:g} s of fuzz (loop starved or stuck?)")
            assert v._thread.is_alive(), v.error
            c = (gcs, api)[k % 2]
            kind = rng.choice(tuple(sent))
            frame = c.pack(rng.choice(valid_frames))
            if kind == "random":
                data = bytes(rng.randrange(256) for _ in range(rng.randint(1, 300)))
                if rng.random() < 0.5:
                    data = bytes([rng.choice((0xFD, 0xFE))]) + data
            elif kind == "truncated":
                data = frame[: rng.randint(1, max(1, len(frame) - 1))]
            elif kind == "bitflip":
                b = bytearray(frame)
                for _ in range(rng.randint(1, 3)):
                    b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
                data = bytes(b)
            else:
                data = frame
            c.send_raw(data)
            sent[kind] += 1
            k += 1
            if k % 20 == 0:
                ctl.heartbeat()
                gcs.drain()
                api.drain()
                ctl.drain()
                p = v.sim.pos
                worst = max(worst, math.dist(p, hover))
                time.sleep(0.05)  # ≈ 400 datagrams/s over both ports, within the per-peer rate
        assert v._thread.is_alive() and v.error is None, v.error
        assert v.services.stats.handler_errors == errors0, "a handler raised on fuzzed input"
        raised = [r for r in caplog.records if r.exc_info]
        assert not raised, raised[0].getMessage()  # e.g. a command handler's "internal error"
        worst = max(worst, math.dist(v.sim.pos, hover))
        assert worst < 0.3, f"hover drifted {worst:.3f} m under fuzz"
        assert v.parts.core.armed
        st = [ln.stats for ln in v.services.links]
        assert all(s.rx_bad + s.rx_truncated > 50 for s in st), st
        assert sum(s.rx_messages for s in st) > sent["extreme"] // 2
        print(f"fuzz: {sent}, worst deviation {worst:.3f} m, "
              f"{sum(s.rx_bad for s in st)} bad, {sum(s.rx_truncated for s in st)} truncated, "
              f"{sum(s.rx_unknown for s in st)} unknown")
    finally:
        for c in (gcs, api, ctl):
            c.close()
        v.stop()

