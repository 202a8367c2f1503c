"""`mission {upload,download,clear,start,status}` and `fly` (a whole mission, summarised)."""

from __future__ import annotations

from gcs_tools import missionfiles
from gcs_tools.cli.common import CliError, open_client, print_json
from gcs_tools.client import enum_name
from gcs_tools.flights import fly_mission


def cmd_mission(a) -> int:
    if a.action == "upload":
        if not a.file:
            raise CliError("mission upload needs a FILE")
        mf = missionfiles.load(a.file)
        with open_client(a) as c:
            c.mission_upload(mf.items)
            if mf.fence:
                c.mission_upload(mf.fence, missionfiles.FENCE)
            if mf.rally:
                c.mission_upload(mf.rally, missionfiles.RALLY)
            print(f"uploaded {len(mf.items)} items"
                  + (f", {len(mf.fence)} fence items" if mf.fence else "")
                  + (f", {len(mf.rally)} rally points" if mf.rally else "") + f" from {a.file}")
        return 0
    with open_client(a) as c:
        if a.action == "download":
            mf = missionfiles.MissionFile(items=c.mission_download(), home=c.tm.home)
            mf.fence = c.mission_download(missionfiles.FENCE)
            mf.rally = c.mission_download(missionfiles.RALLY)
            if a.file:
                missionfiles.save(mf, a.file)
                print(f"saved {len(mf.items)} items to {a.file}")
            elif a.json:
                print_json([vars(w) for w in mf.items])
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
            c.pump(0.3)
            if not c.tm.armed:  # PX4 would switch to Mission mode on the ground: nothing flies
                raise CliError("mission start: the vehicle is disarmed, nothing would fly; arm "
                               "first (coax-gcs arm), or coax-gcs fly FILE (arms, takes off, flies)")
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
                print_json(d)
            else:
                print(f"item {d['current']} of {d['total']}, {d['state']}, mode {d['mode']}")
    return 0


def cmd_fly(a) -> int:
    mf = missionfiles.load(a.file)  # a bad file fails before connecting
    with open_client(a) as c:
        c.snapshot(2.0)
        if c.tm.armed:
            raise CliError("the vehicle is already armed; fly starts from the ground")
        summ = fly_mission(c, mf, takeoff_alt=a.alt, flight_timeout=a.flight_timeout,
                           progress=not a.json)
        if a.json:
            print_json(summ.as_dict())
        else:
            print(summ.table())
    return 0
