"""Fuzz over both MAVLink ports (GCS and API link) while the vehicle hovers: random bytes,
truncated and bit-flipped frames, and valid frames of every message the vehicle parses (its
handler table, `MavlinkServices.handlers`) with edge-case fields (NaN, ±inf, ±3.4e38, ±1e30,
type limits, empty, full-length and over-long strings), unsigned and, on a vehicle with a
signing key, signed with the key, with a wrong key or not at all. No exception escapes (the loop
thread lives; no handler, builder, command or service poll raised: `MavlinkServices.errors()`),
the bad input is counted, the hover holds within 0.3 m, and every state file (parameters,
missions, signing) loads cleanly on a restart on the same state directory.

Bounded by default (about 60 s for both runs); ``COAX_FUZZ_S=600`` fuzzes each run that many
wall seconds (the long run, docs/safety.md "Input validation").

Left out on purpose: commands whose every parameter is optional (NAV_LAND, NAV_RETURN_TO_LAUNCH,
DO_PAUSE_CONTINUE): with NaN parameters they are valid requests, not bad input, and the vehicle
would rightly obey them. SETUP_SIGNING goes to the broadcast system (0) so it is parsed and
handled but installs no key.
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
import random
import time
from collections import Counter

import pytest
from support.mavlink_harness import GcsClient, M, Vehicle, hover

from autopilot.mavlink.signing import sign_client

SEED = 2026
FUZZ_SIM_S = 10.0  # the fuzz lasts at least this long in simulated time (the hover under attack)
#: ... and at least this long in wall time (each run; the long run: COAX_FUZZ_S)
FUZZ_WALL_S = float(os.environ.get("COAX_FUZZ_S", "12"))
FUZZ_WALL_CAP_S = FUZZ_WALL_S + 300.0  # generous: a loaded machine slows the vehicle; ends a hang
KEY = hashlib.sha256(b"coaxpilot fuzz key").digest()
WRONG_KEY = hashlib.sha256(b"not the key").digest()
EXCLUDED_COMMANDS = {M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, M.MAV_CMD_DO_PAUSE_CONTINUE}
FLOATS = (math.nan, math.inf, -math.inf, 3.4e38, -3.4e38, 1e30, -1e30, 1e-45, 1.17549435e-38, -0.0)
INT_RANGES = {"b": (-128, 127), "B": (0, 255), "h": (-32768, 32767), "H": (0, 65535),
              "i": (-2**31, 2**31 - 1), "I": (0, 2**32 - 1), "q": (-2**63, 2**63 - 1),
              "Q": (0, 2**64 - 1)}


def _value(rng: random.Random, fmt: str, length: int):
    if fmt == "s":  # empty, full-length (no NUL), over-long (the encoder cuts it to the field)
        n = rng.choice((0, max(length, 1), max(length, 1) + 8))
        return bytes(rng.randrange(1, 256) for _ in range(n))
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


def _signing(c: GcsClient, mode: str) -> None:
    """How `c` packs its next frame: "signed" (the vehicle's key), "badkey", or "unsigned"."""
    if mode == "unsigned":
        c.mav.signing.sign_outgoing = False
    else:
        sign_client(c.mav, KEY if mode == "signed" else WRONG_KEY)


def _restart_loads_state(tmp_path) -> dict[str, str | None]:
    """A new vehicle on the same state directory: what each state file's loader said."""
    v = Vehicle(tmp_path, [None], signing_file=tmp_path / "signing.json")
    try:
        return {"params": v.services.params.problem, "missions": v.services.missions.store.problem,
                "signing": v.services.signing.problem}
    finally:
        v.stop()


@pytest.mark.slow
@pytest.mark.timeout(FUZZ_WALL_CAP_S + 120.0)  # the long run outlasts pytest-timeout's default
@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
def test_fuzz_both_ports_while_hovering(tmp_path, caplog, signed):
    caplog.set_level(logging.ERROR)
    rng = random.Random(SEED + signed)
    gcs, api, ctl = GcsClient(), GcsClient(sysid=245), GcsClient(sysid=250)
    kw = {"signing_key": KEY} if signed else {}
    v = Vehicle(tmp_path, [gcs.addr, api.addr], signing_file=tmp_path / "signing.json", **kw).start()
    for c, port in zip((gcs, api), v.ports, strict=True):
        c.vehicle = ("127.0.0.1", port)
    ctl.vehicle = gcs.vehicle
    if signed:
        _signing(ctl, "signed")
    try:
        hover_pos = hover(v, ctl)
        t_fuzz0 = v.sim.t
        errors0 = v.services.stats.handler_errors

        commands = [c for c in v.services.commands.supported() if c not in EXCLUDED_COMMANDS]
        commands += [0, 65535, 31000]  # unknown ones
        handled = sorted(set(v.services.handlers) - {"HEARTBEAT"}) + ["HEARTBEAT"]
        classes = _classes(handled)
        in_dialect = {c.msgname for c in M.mavlink_map.values()}
        assert len(classes) == len([n for n in handled if n in in_dialect]) >= 20
        worst = 0.0
        sent = {"random": 0, "truncated": 0, "bitflip": 0, "extreme": 0}
        per_type: Counter[str] = Counter()
        per_auth: Counter[str] = Counter()
        wall0 = time.monotonic()
        wall_cap = wall0 + FUZZ_WALL_CAP_S
        k = 0
        # until the vehicle has flown FUZZ_SIM_S under fuzz and FUZZ_WALL_S have passed: on a
        # loaded machine the loop runs slower, the fuzz lasts longer in wall time, and the hover
        # is judged on as much flight
        while v.sim.t - t_fuzz0 < FUZZ_SIM_S or time.monotonic() - wall0 < FUZZ_WALL_S:
            assert time.monotonic() < wall_cap, (
                f"the vehicle flew only {v.sim.t - t_fuzz0:.1f} of {FUZZ_SIM_S:g} simulated "
                f"seconds in {FUZZ_WALL_CAP_S:g} s of fuzz (loop starved or stuck?)")
            assert v._thread.is_alive(), v.error
            c = (gcs, api)[k % 2]
            kind = rng.choice(tuple(sent))
            cls = rng.choice(classes)
            msg = extreme_message(rng, cls, commands)
            if cls.msgname == "PARAM_SET":  # only non-finite values (finite ones may be legal)
                msg.param_value = rng.choice((math.nan, math.inf, -math.inf))
                msg.param_id = rng.choice(v.parts.registry.names()).encode()
            auth = rng.choice(("signed", "badkey", "unsigned")) if signed else "unsigned"
            _signing(c, auth)
            frame = c.pack(msg)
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
                per_type[cls.msgname] += 1
                per_auth[auth] += 1
            c.send_raw(data)
            sent[kind] += 1
            k += 1
            if k % 20 == 0:
                ctl.heartbeat()
                gcs.drain()
                api.drain()
                ctl.drain()
                p = v.sim.pos
                worst = max(worst, math.dist(p, hover_pos))
                time.sleep(0.05)  # ≈ 400 datagrams/s over both ports, within the per-peer rate
        assert v._thread.is_alive() and v.error is None, v.error
        assert v.services.stats.handler_errors == errors0, "a handler raised on fuzzed input"
        assert v.services.errors() == {}, v.services.errors()
        raised = [r for r in caplog.records if r.exc_info]
        assert not raised, raised[0].getMessage()  # e.g. a command handler's "internal error"
        worst = max(worst, math.dist(v.sim.pos, hover_pos))
        assert worst < 0.3, f"hover drifted {worst:.3f} m under fuzz"
        assert v.parts.core.armed
        assert set(per_type) == {c.msgname for c in classes}, "a parsed message was never fuzzed"
        st = [ln.stats for ln in v.services.links]
        assert all(s.rx_bad + s.rx_truncated > 50 for s in st), st
        assert sum(s.rx_messages for s in st) > sent["extreme"] // 2
        sg = v.services.signing.stats
        if signed:
            assert sg.signed_ok > 0 and sg.bad_signature > 0 and sg.refused > 0, sg
        print(f"fuzz ({'signed' if signed else 'unsigned'}): {sum(sent.values())} datagrams in "
              f"{time.monotonic() - wall0:.0f} s ({v.sim.t - t_fuzz0:.0f} simulated s): {sent}, "
              f"{len(per_type)} message types, {dict(per_auth)}, worst deviation {worst:.2e} m, "
              f"{sum(s.rx_bad for s in st)} bad, {sum(s.rx_truncated for s in st)} truncated, "
              f"{sum(s.rx_unknown for s in st)} unknown, {sum(s.rx_messages for s in st)} parsed, "
              f"signing {sg}, saturated fields {v.services.telemetry.fit.stats.fields}")
    finally:
        for c in (gcs, api, ctl):
            c.close()
        v.stop()
    # every state file the fuzz may have written loads on a restart on the same directory
    assert _restart_loads_state(tmp_path) == {"params": None, "missions": None, "signing": None}
