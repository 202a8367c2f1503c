"""`coax-gcs sticks` without a vehicle (gcs_tools/cli/sticks.py): the script's grammar and its
one-line refusals, the keys' steps, and the MANUAL_CONTROL bytes as QGroundControl packs them."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import development as M

from gcs_tools.cli.common import CliError
from gcs_tools.cli.sticks import StickSegment, apply_key, at, manual_control, parse_script


def test_script_segments_keep_values_until_changed(tmp_path):
    segs = parse_script("t=0 pitch=0.5; t=2 yaw=-0.3 throttle=0.7; t=4 pitch=0")
    assert [s.t for s in segs] == [0.0, 2.0, 4.0]
    assert (segs[1].pitch, segs[1].yaw, segs[1].throttle) == (0.5, -0.3, 0.7)
    assert (segs[2].pitch, segs[2].yaw, segs[2].roll) == (0.0, -0.3, 0.0)
    assert at(segs, 3.9) is segs[1] and at(segs, 4.0) is segs[2]
    f = tmp_path / "s.txt"
    f.write_text("# a file\nt=0 roll=1\n\nt=1 roll=0  # back\n")
    assert [s.roll for s in parse_script(f"@{f}")] == [1.0, 0.0]


@pytest.mark.parametrize("script, needle", [
    ("t=0 pitch=1.5", "pitch=1.5 not in [-1, 1]"), ("t=0 throttle=-0.1", "throttle=-0.1 not in [0, 1]"),
    ("pitch=0.2", "has no t=SECONDS"), ("t=1 x=0", "unknown key 'x'"), ("t=0 pitch=nan", "is not key=number"),
    ("t=2 pitch=0; t=1 pitch=1", "not before the previous"), ("", "is empty"),
])
def test_bad_scripts_are_refused(script, needle):
    with pytest.raises(CliError) as e:
        parse_script(script)
    assert needle in str(e.value)


def test_keys_step_the_sticks_within_their_ranges():
    s = StickSegment(0.0, 0.0, 0.0, 0.0, 0.5)
    for _ in range(6):
        s = apply_key(s, "w", 0.0)
    assert s.pitch == 1.0  # clamped
    s = apply_key(apply_key(s, "f", 0.0), "a", 0.0)
    assert (s.throttle, s.roll) == (0.4, -0.25)
    assert apply_key(s, "?", 0.0) is s and apply_key(s, "x", 0.0) is None
    assert apply_key(s, " ", 0.0) == StickSegment(0.0, 0.0, 0.0, 0.0, 0.5)


def test_manual_control_as_qgc_packs_it():
    m = manual_control(1, StickSegment(0.0, -0.25, 0.5, 1.0, 0.75))
    assert isinstance(m, M.MAVLink_manual_control_message)
    assert (m.target, m.x, m.y, m.z, m.r) == (1, 500, -250, 750, 1000)
