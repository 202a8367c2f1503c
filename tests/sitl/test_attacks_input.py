"""Red-team input attacks against a hovering `coax-sitl` on 127.0.0.1 (issue 27, "one packet
must not kill it"): values the vehicle cannot represent or fly, sent as real MAVLink.

1. DO_SET_HOME param7 = 1e7 m while hovering: was ACCEPTED, and 0.3 s later GLOBAL_POSITION_INT's
   relative_alt overflowed int32, the autopilot died and coax-sitl stopped the simulator.
2. Legacy MISSION_ITEM x = 1e30 in a rally point, a fence circle and a non-position plan item: was
   saved, and the lists could no longer be downloaded, after restarts too.
3. DO_SET_HOME lat 90 / alt 1e6 during Return: the vehicle landed saturated, armed, in EMERGENCY.
4. A restart on the same state directory: every list downloads.

Each is now refused (DENIED / a MISSION_ACK error) with a STATUSTEXT naming the field and the
limit (autopilot/mavlink/validate.py), the autopilot lives, and the hover holds within 0.5 m.
Each test records its row (tests/support/attack_record.py).
"""

from __future__ import annotations

import math
import time

import pytest
from pymavlink.dialects.v20 import development as M
from support.attack_record import record
from support.sitl_support import Proc, gcs_port_args, pick_instance, sitl_endpoints, stop_all

from gcs_tools.client import VehicleClient

HOVER_ALT = 2.0
HOVER_TOL_M = 0.5
RALLY, FENCE, PLAN = M.MAV_MISSION_TYPE_RALLY, M.MAV_MISSION_TYPE_FENCE, M.MAV_MISSION_TYPE_MISSION


class Sitl:
    """One coax-sitl on a state directory, with a connected ground station."""

    def __init__(self, d, n: int, state) -> None:
        self.d, self.n, self.state = d, n, state
        self.ep = sitl_endpoints(n)
        self.p = Proc(["-m", "sitl_tools.sitl", "--instance", str(n), *gcs_port_args(n), "--speed", "1",
                       "--estimator", "truth", "--sensors", "ideal", "--log-level", "WARNING",
                       "--state-dir", str(state), "--log-dir", str(d / "logs")],
                      str(d / f"sitl-{time.monotonic_ns()}.log"), cwd=str(d))
        self.c = VehicleClient(f"udpin:127.0.0.1:{self.ep.gcs_remote}", self.ep.sysid, timeout=30)
        self.c.connect(30)

    def alive(self) -> bool:
        return self.p.p.poll() is None

    def close(self) -> None:
        self.c.close()
        stop_all(self.p)


def _pos(c: VehicleClient) -> tuple[float, float, float]:
    return c.tm.pos_ned


def _hover_error(c: VehicleClient, ref, seconds: float) -> float:
    """The largest distance from `ref` (NED) over `seconds` of telemetry (pumping all along)."""
    worst = 0.0
    end = time.monotonic() + seconds
    t0 = c.tm.time_boot_s
    while time.monotonic() < end:
        c.pump(0.05)
        worst = max(worst, math.dist(_pos(c), ref))
    assert c.tm.time_boot_s > t0, "no LOCAL_POSITION_NED while watching the hover"
    return worst


def _text(c: VehicleClient, since: float, needle: str, timeout: float = 3.0) -> str:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        hit = [t for t in c.recent_text(since, M.MAV_SEVERITY_DEBUG) if needle in t]
        if hit:
            return hit[-1]
        c.pump(0.05)
    raise AssertionError(f"no STATUSTEXT with {needle!r}: {c.recent_text(since, M.MAV_SEVERITY_DEBUG)}")


@pytest.fixture(scope="module")
def sitl(tmp_path_factory):
    d = tmp_path_factory.mktemp("attacks_input")
    s = Sitl(d, pick_instance(85), d / "state")
    try:
        c = s.c
        c.param_set("COM_DISARM_PRFLT", -1.0)
        c.param_set("RTL_RETURN_ALT", HOVER_ALT)
        for _ in range(40):
            try:
                c.arm()
                break
            except Exception:
                c.pump(0.5)
        c.takeoff(HOVER_ALT)
        c.wait_until(lambda tm: abs(-tm.pos_ned[2] - HOVER_ALT) < 0.05
                     and math.hypot(*tm.vel_ned) < 0.05, 40, "a settled hover")
        c.pump(1.0)
        yield s
    finally:
        s.close()


def test_attack_set_home_1e7_while_hovering(sitl):
    c = sitl.c
    ref = _pos(c)
    lat, lon = c.tm.lat, c.tm.lon
    since = time.monotonic()
    res = c.command(M.MAV_CMD_DO_SET_HOME, 0, math.nan, math.nan, math.nan, lat, lon, 1e7, check=False)
    assert res == M.MAV_RESULT_DENIED
    why = _text(c, since, "home altitude")
    assert "20000" in why
    err = _hover_error(c, ref, 3.0)  # the old crash came 0.3 s after the ACK
    assert sitl.alive(), sitl.p.text()[-2000:]
    assert c.tm.alt_rel == pytest.approx(HOVER_ALT, abs=HOVER_TOL_M)  # relative_alt still sane
    assert err < HOVER_TOL_M, err
    record("input_set_home_1e7", "DO_SET_HOME param7 = 1e7 m while hovering",
           f"DENIED, STATUSTEXT '{why}'; autopilot alive, hover held", hover_err_m=err)


def _legacy_upload(c: VehicleClient, mt: int, frame: int, cmd: int, x: float):
    """MISSION_COUNT 1, then a legacy float MISSION_ITEM whatever the request; the MISSION_ACK."""
    c.send(M.MAVLink_mission_count_message(c.sysid, c.compid, 1, mt))
    c.wait(lambda m: m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST")
           and m.mission_type == mt and m.seq == 0, 3, "a mission request")
    c.send(M.MAVLink_mission_item_message(c.sysid, c.compid, 0, frame, cmd, 0, 1, 5.0, 0, 0, 0,
                                          x, 8.545594, 5.0, mt))
    return c.wait(lambda m: m.get_type() == "MISSION_ACK" and m.mission_type == mt, 3, "MISSION_ACK")


def test_attack_legacy_mission_item_1e30_while_hovering(sitl):
    c = sitl.c
    ref = _pos(c)
    lat = c.tm.lat
    cases = ((RALLY, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_RALLY_POINT),
             (FENCE, M.MAV_FRAME_GLOBAL, M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION),
             (PLAN, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED))
    texts = []
    for mt, frame, cmd in cases:
        since = time.monotonic()
        ack = _legacy_upload(c, mt, frame, cmd, 1e30)
        assert ack.type == M.MAV_MISSION_INVALID_PARAM5_X, (mt, ack)
        texts.append(_text(c, since, "refused: x ("))
    # a good rally point goes in, so the restart below has a list to load
    ack = _legacy_upload(c, RALLY, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_RALLY_POINT, lat)
    assert ack.type == M.MAV_MISSION_ACCEPTED
    for mt in (RALLY, FENCE, PLAN):
        items = c.mission_download(mt)
        assert len(items) == (1 if mt == RALLY else 0)
    err = _hover_error(c, ref, 1.0)
    assert sitl.alive() and err < HOVER_TOL_M, err
    record("input_legacy_item_1e30", "legacy MISSION_ITEM x = 1e30 in a rally point, a fence circle "
           "and a non-position plan item, while hovering",
           f"each MAV_MISSION_INVALID_PARAM5_X, STATUSTEXT '{texts[0]}'; every list downloads",
           hover_err_m=err, refused=len(texts))


def test_attack_home_lat90_alt1e6_during_return(sitl):
    c = sitl.c
    home0 = c.home_or_fail()
    c.rtl()
    since = time.monotonic()
    res = c.command(M.MAV_CMD_DO_SET_HOME, 0, math.nan, math.nan, math.nan, 90.0, home0[1], 1e6,
                    check=False)
    assert res == M.MAV_RESULT_DENIED
    why = _text(c, since, "DO_SET_HOME")
    since = time.monotonic()  # the same latitude at a sane altitude: beyond the vehicle's reach
    res = c.command(M.MAV_CMD_DO_SET_HOME, 0, math.nan, math.nan, math.nan, 90.0, home0[1],
                    home0[2], check=False)
    assert res == M.MAV_RESULT_DENIED
    why2 = _text(c, since, "MIS_DIST_MAX")
    c.wait_until(lambda tm: not tm.armed, 30, "landed and disarmed at home")
    assert sitl.alive()
    assert c.tm.system_status != M.MAV_STATE_EMERGENCY
    home = c.home_or_fail()
    assert home == pytest.approx(home0, abs=1e-6)
    n, e, _ = _pos(c)
    hn, he, _ = c.tm.home_local_ned
    miss = math.hypot(n - hn, e - he)
    assert miss < HOVER_TOL_M, miss
    record("input_home_lat90_return", "DO_SET_HOME lat 90, alt 1e6 m during Return (and lat 90 "
           "at home's altitude)", f"both DENIED, STATUSTEXT '{why}' and '{why2}'; landed at "
           "home and disarmed, not EMERGENCY",
           landing_err_m=miss)


def test_attack_restart_on_the_same_state_downloads_every_list(sitl):
    """After the attacks: coax-sitl again on the same state directory loads the saved lists and
    serves them (a stored 1e30 item used to make the download fail here)."""
    c = sitl.c
    for mt in (RALLY, FENCE, PLAN):  # the attacks first, as above, so the test stands alone
        ack = _legacy_upload(c, mt, M.MAV_FRAME_MISSION, M.MAV_CMD_NAV_RALLY_POINT, 1e30)
        assert ack.type in (M.MAV_MISSION_INVALID_PARAM5_X, M.MAV_MISSION_UNSUPPORTED), ack
    ack = _legacy_upload(c, RALLY, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_RALLY_POINT, 47.3977)
    assert ack.type == M.MAV_MISSION_ACCEPTED
    sitl.close()
    s = Sitl(sitl.d, pick_instance(85), sitl.state)
    try:
        got = {mt: s.c.mission_download(mt) for mt in (PLAN, FENCE, RALLY)}
        assert [len(got[mt]) for mt in (PLAN, FENCE, RALLY)] == [0, 0, 1]
        log = s.p.text()
        assert "moved to" not in log and "Traceback" not in log, log[-2000:]
        record("input_restart_download", "restart coax-sitl on the attacked state directory, "
               "download plan, fence and rally", "all three lists download (0, 0, 1 items)",
               rally_items=len(got[RALLY]))
    finally:
        s.close()
