"""Our ULog topics that carry a PX4 name have PX4's field names and types (fast tier).

Why: Flight Review and PlotJuggler read fields by PX4's names; a field with the right name and
the wrong type (or a typo) is a plot that silently does not draw. The PX4 definitions are
transcribed as test data (tests/unit/data/px4_msg_fields.json: each message's file and commit in
PX4-Autopilot, the fields we log); every field of ours must be one of PX4's, of PX4's type.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from autopilot.ulog.topics import TOPICS

DATA = json.loads((Path(__file__).parent / "data" / "px4_msg_fields.json").read_text())
#: ULog type names (pyulog / PX4's logger) → PX4 .msg base types
ULOG_TO_MSG = {"float": "float32", "double": "float64", "bool": "bool", "uint8_t": "uint8",
               "int8_t": "int8", "uint16_t": "uint16", "int16_t": "int16", "uint32_t": "uint32",
               "int32_t": "int32", "uint64_t": "uint64", "int64_t": "int64"}
PX4_TOPICS = sorted(k for k in DATA if not k.startswith("_"))


def _msg_type(ulog_type: str) -> str:
    base, _, n = ulog_type.partition("[")
    return ULOG_TO_MSG[base] + (f"[{n}" if n else "")


def test_the_px4_messages_checked_are_topics_we_log():
    assert set(PX4_TOPICS) <= set(TOPICS)


@pytest.mark.parametrize("topic", PX4_TOPICS)
def test_our_fields_are_px4s_with_px4s_types(topic):
    px4 = dict(DATA[topic]["fields"], **DATA[topic].get("legacy", {}))
    ours = {name: _msg_type(t) for t, name in TOPICS[topic]}
    unknown = sorted(set(ours) - set(px4))
    assert not unknown, f"{topic}: not in {DATA[topic]['source']}: {unknown}"
    wrong = {n: (t, px4[n]) for n, t in ours.items() if px4[n] != t}
    assert not wrong, f"{topic}: (ours, PX4's) {wrong}"


def test_a_wrong_type_would_be_caught():
    """The check itself: float vs float64 differs, an array's length counts."""
    assert _msg_type("float[3]") == "float32[3]" != DATA["vehicle_thrust_setpoint"]["fields"]["timestamp_sample"]
    assert _msg_type("float[8]") != "float32[12]"
