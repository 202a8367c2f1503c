"""gcs_tools.client's mission upload against a scripted vehicle over real UDP: the vehicle asks
with the legacy MISSION_REQUEST (as ours does after lost INT requests), the client answers with
MISSION_ITEM_INT all the same (no float32 rounding of the coordinates)."""

from __future__ import annotations

import socket
import threading

from pymavlink.dialects.v20 import common as mavlink

from gcs_tools.client import VehicleClient, WireItem

M = mavlink


def test_legacy_request_is_answered_with_an_int_item():
    vs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    vs.bind(("127.0.0.1", 0))
    vs.settimeout(5.0)
    got: list = []

    def vehicle() -> None:
        mav = mavlink.MAVLink(None, 1, 1)
        rx = mavlink.MAVLink(None)
        asked = False
        while True:
            data, addr = vs.recvfrom(65535)
            for m in rx.parse_buffer(data) or []:
                t = m.get_type()
                if t == "MISSION_COUNT" and not asked:
                    asked = True
                    vs.sendto(M.MAVLink_mission_request_message(m.get_srcSystem(), m.get_srcComponent(),
                                                                0, 0).pack(mav), addr)
                elif t in ("MISSION_ITEM", "MISSION_ITEM_INT"):
                    got.append(m)
                    vs.sendto(M.MAVLink_mission_ack_message(m.get_srcSystem(), m.get_srcComponent(),
                                                            M.MAV_MISSION_ACCEPTED, 0).pack(mav), addr)
                    return

    th = threading.Thread(target=vehicle, daemon=True)
    th.start()
    item = WireItem(M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT, 0.0, 0.0, 0.0, 0.0,
                    47.3977555, 8.5455609, 2.0, 1, 0, 0)
    try:
        with VehicleClient(f"udpout:127.0.0.1:{vs.getsockname()[1]}", 1, timeout=5) as c:
            c.mission_upload([item])
    finally:
        th.join(5)
        vs.close()
    (m,) = got
    assert m.get_type() == "MISSION_ITEM_INT"
    assert (m.x, m.y) == (473977555, 85455609)  # exact degE7, not float32-rounded degrees
