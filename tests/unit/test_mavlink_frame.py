"""`autopilot.mavlink.links.frame_v2`: the bytes of pymavlink's own MAVLink 2 `pack`, for every
message of the dialect the services use (random values, zeros that truncate, every seq)."""

from __future__ import annotations

import random

from pymavlink.dialects.v20 import development as M

from autopilot.mavlink.links import frame_v2

_INT = {"int8_t": (-128, 127), "uint8_t": (0, 255), "uint8_t_mavlink_version": (0, 255),
        "int16_t": (-(2**15), 2**15 - 1), "uint16_t": (0, 2**16 - 1),
        "int32_t": (-(2**31), 2**31 - 1), "uint32_t": (0, 2**32 - 1),
        "int64_t": (-(2**63), 2**63 - 1), "uint64_t": (0, 2**64 - 1)}


def _value(rnd: random.Random, ftype: str, n: int, zero: bool):
    if ftype == "char":
        text = "" if zero else "".join(rnd.choice("abcXYZ_09") for _ in range(rnd.randint(1, n or 1)))
        return text.encode()  # pymavlink's constructors take the raw bytes of a char array
    def one():
        if zero:
            return 0.0 if ftype in ("float", "double") else 0
        if ftype in ("float", "double"):
            return rnd.uniform(-1e3, 1e3)
        lo, hi = _INT[ftype]
        return rnd.randint(lo, hi)
    return [one() for _ in range(n)] if n else one()


def _message(cls, rnd: random.Random, zero_share: float):
    ordered = list(cls.ordered_fieldnames)
    args = []
    for name, ftype in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        n = cls.array_lengths[ordered.index(name)]
        args.append(_value(rnd, ftype, n, rnd.random() < zero_share))
    return cls(*args)


def test_frame_v2_is_pymavlinks_pack_for_every_message():
    rnd = random.Random(31)
    mav = M.MAVLink(None, srcSystem=7, srcComponent=1)
    checked = 0
    for cls in M.mavlink_map.values():
        for zero_share in (0.0, 0.5, 1.0):  # all zeros: the payload truncates to one byte
            msg = _message(cls, rnd, zero_share)
            seq = rnd.randrange(256)
            mav.seq = seq
            want = msg.pack(mav)
            assert frame_v2(msg, seq, 7, 1) == want, cls.msgname
            checked += 1
    assert checked > 600  # every message of the dialect, three times


def test_a_sent_message_is_unchanged_and_packs_again():
    """frame_v2 leaves no attribute behind: the same message packs by pymavlink afterwards."""
    mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
    msg = M.MAVLink_attitude_message(1234, 0.1, -0.2, 0.3, 0.0, 0.0, 0.0)
    first = frame_v2(msg, 0, 1, 1)
    assert "_pack" not in vars(msg)
    assert msg.pack(mav) == first
