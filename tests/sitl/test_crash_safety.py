"""Crash safety of every persistent file.

1. SIGKILL at random moments (seeded) of a process that keeps writing parameters and missions
   through the autopilot's own writers (ParamSaver's thread, MissionStore's BackgroundWriter),
   50 times: after each kill both files load cleanly, each holds one complete generation (old
   or new, never a mix, never going back), and no temp file survives the next start.
2. Damaged files on start (truncated, bit-flipped, garbage, wrong shape) for parameters,
   missions and the signing key: one clear message, the bad file kept aside, defaults, no crash,
   never half a mission.
3. One real restart: coax-sitl started on the state the kill loop left behind loads it and flies
   the saved mission to the end.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import random
import signal
import time
from pathlib import Path

import pytest
from support.mavlink_harness import M, Vehicle
from support.sitl_support import Proc, gcs_port_args, pick_instance, sitl_endpoints, stop_all

from autopilot.app import DEFAULT_HOME, build_autopilot
from autopilot.commander.mission import MissionItem
from autopilot.geo import GeoOrigin
from autopilot.mavlink.missions import FENCE, PLAN, RALLY, MissionStore
from autopilot.mavlink.outbox import Outbox
from autopilot.mavlink.params import ParamSaver, ParamService, load_sealed_yaml
from autopilot.mavlink.signing import SigningState
from autopilot.mavlink.statustext import StatusTextService
from autopilot.mavlink.storage import BackgroundWriter, CorruptFile

REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
#: parameters written by the kill loop; each generation g sets all three from g
GEN_PARAMS = ("MPC_XY_CRUISE", "MIS_TAKEOFF_ALT", "MPC_ACC_HOR")


def gen_values(g: int) -> dict[str, float]:
    k = g % 97 + 1
    return {"MPC_XY_CRUISE": 0.5 + 0.005 * k, "MIS_TAKEOFF_ALT": 1.5 + 0.005 * k,
            "MPC_ACC_HOR": 0.5 + 0.002 * k}


def gen_mission(g: int, origin: GeoOrigin) -> list[MissionItem]:
    """Take-off, two waypoints 1–2 m from home, land: z of every item carries g."""
    k = g % 97 + 1
    pts = [(0.0, 0.0, M.MAV_CMD_NAV_TAKEOFF), (1.0 + 0.01 * k, 0.0, M.MAV_CMD_NAV_WAYPOINT),
           (1.0, 1.0, M.MAV_CMD_NAV_WAYPOINT), (0.0, 0.0, M.MAV_CMD_NAV_LAND)]
    out = []
    for seq, (n, e, cmd) in enumerate(pts):
        lat, lon, _ = origin.to_global(n, -e, 0.0)
        out.append(MissionItem(seq=seq, frame=REL, command=cmd, current=0, autocontinue=1,
                               param1=0.0, param2=0.3, param3=0.0, param4=float("nan"),
                               x=int(round(lat * 1e7)), y=int(round(lon * 1e7)),
                               z=0.0 if cmd == M.MAV_CMD_NAV_LAND else 1.5 + 0.001 * k,
                               mission_type=PLAN))
    return out


_PARTS = []


def _parts():
    """Built once in the test process; forked children inherit it (no import/build per kill)."""
    if not _PARTS:
        _PARTS.append(build_autopilot())
    return _PARTS[0]


def _writer(param_file: str, mission_file: str, start_gen: int, ready) -> None:
    """The child: rewrite both files as fast as the real writers go, until killed."""
    reg = _parts().registry
    saver = ParamSaver(reg, Path(param_file))
    store = MissionStore(Path(mission_file), BackgroundWriter())
    origin = GeoOrigin(*DEFAULT_HOME)
    ready.set()
    g = start_gen
    while True:
        g += 1
        for name, val in gen_values(g).items():
            reg.set(name, val)
        saver.request()  # the background saver thread, as for a PARAM_SET
        store.set(PLAN, gen_mission(g, origin))  # the background writer, as for an upload
        time.sleep(0.0005)


def _generation_of_params(path: Path) -> int | None:
    """Start the real ParamService on the file (as the autopilot does) and read back."""
    reg = build_autopilot().registry
    text = StatusTextService(Outbox([]))
    svc = ParamService(reg, Outbox([]), text, path)
    svc.close()
    assert svc.problem is None, svc.problem
    vals = {n: reg.get(n) for n in GEN_PARAMS if reg.get(n) != reg.spec(n).default}
    got = vals
    if not got:
        return None
    matches = [g for g in range(1, 98) if all(
        abs(gen_values(g)[n] - got.get(n, float("nan"))) < 1e-12 for n in GEN_PARAMS)]
    assert len(matches) == 1, f"parameter file mixes generations: {got}"
    return matches[0]


def _generation_of_mission(path: Path) -> int | None:
    store = MissionStore(path, None)
    lists = store.load()
    assert store.problem is None, store.problem
    items = lists[PLAN]
    if not items:
        return None
    assert len(items) == 4, f"half a mission: {len(items)} items"
    ks = {round((it.z - 1.5) / 0.001) for it in items if it.command != M.MAV_CMD_NAV_LAND}
    assert len(ks) == 1, f"mission mixes generations: {ks}"
    k = ks.pop()
    assert items[1].x == gen_mission(k - 1, GeoOrigin(*DEFAULT_HOME))[1].x
    return k


def test_sigkill_during_param_and_mission_writes_50_times(tmp_path):
    _parts()
    ctx = mp.get_context("fork")
    rng = random.Random(9)
    pf, mf = tmp_path / "params-1.yaml", tmp_path / "missions-1.json"
    kills = temps = 0
    seen_p: list[int] = []
    seen_m: list[int] = []
    for i in range(50):
        ready = ctx.Event()
        p = ctx.Process(target=_writer, args=(str(pf), str(mf), i * 1000, ready), daemon=True)
        p.start()
        assert ready.wait(30)
        time.sleep(rng.uniform(0.0, 0.12))
        os.kill(p.pid, signal.SIGKILL)
        p.join(10)
        assert p.exitcode == -signal.SIGKILL
        kills += 1
        temps += len(list(tmp_path.glob(".*.tmp")))
        # what a restart sees: both files whole (load raises or asserts otherwise)
        gp = _generation_of_params(pf) if pf.exists() else None
        gm = _generation_of_mission(mf) if mf.exists() else None
        if gp is not None:
            seen_p.append(gp)
        if gm is not None:
            seen_m.append(gm)
        assert not list(tmp_path.glob(".*.tmp")), "a restart left a temp file behind"
    assert kills == 50
    print(f"{temps} temp files left by kills (removed at start); generations seen: "
          f"{len(set(seen_p))} params, {len(set(seen_m))} missions")
    assert len(seen_p) >= 40 and len(seen_m) >= 40, "the writers hardly ever got to write"
    assert len(set(seen_p)) > 5 and len(set(seen_m)) > 5, "kills did not land at varied moments"
    assert not list(tmp_path.glob("*.corrupt-*")), "a kill produced a damaged file"


# ---------------------------------------------------------------------- damaged files on start
def _services(tmp_path, **kw):
    v = Vehicle(tmp_path, [("127.0.0.1", 9)], param_file=tmp_path / "params.yaml",
                mission_file=tmp_path / "missions.json", signing_file=tmp_path / "signing.json",
                **kw)
    texts = v.services.text.pending()
    return v, [t for _, t in texts]


def _good_state(tmp_path):
    """Write a sound state (parameters, a mission, fence, rally, key) through the real code."""
    v, _ = _services(tmp_path)
    try:
        origin = GeoOrigin(*v.home)
        v.parts.registry.set("MIS_TAKEOFF_ALT", 3.25)
        v.services.params.saver.save_now()
        store = v.services.missions.store
        store.set(PLAN, gen_mission(5, origin))
        store.set(RALLY, [MissionItem(seq=0, frame=REL, command=M.MAV_CMD_NAV_RALLY_POINT,
                                      x=gen_mission(5, origin)[2].x, y=gen_mission(5, origin)[2].y,
                                      z=2.0, mission_type=RALLY)])
        v.services.signing.set_key(bytes(range(1, 33)))
    finally:
        v.stop()


DAMAGE = {
    "truncated": lambda b: b[: len(b) // 2],
    "bit-flipped": lambda b: b[:40] + bytes([b[40] ^ 0x04]) + b[41:],
    "garbage": lambda b: bytes(random.Random(1).randrange(256) for _ in range(300)),
    "empty": lambda b: b"",
    "wrong shape": lambda b: b"[1, 2, 3]\n",
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_damaged_files_on_start_set_aside_defaults_one_message(tmp_path, damage):
    _good_state(tmp_path)
    files = {"params.yaml": "parameter", "missions.json": "missions", "signing.json": "signing"}
    for name in files:
        p = tmp_path / name
        p.write_bytes(DAMAGE[damage](p.read_bytes()))
    (tmp_path / ".missions.json.abc123.tmp").write_text("left by a killed writer")
    v, texts = _services(tmp_path)
    try:
        reg = v.parts.registry
        assert reg.get("MIS_TAKEOFF_ALT") == reg.spec("MIS_TAKEOFF_ALT").default
        lists = v.services.missions.store.lists
        assert lists[PLAN] == [] and lists[FENCE] == [] and lists[RALLY] == []
        assert v.parts.commander.mission == []
        assert not v.services.signing.enabled
        for name in files:
            assert not (tmp_path / name).exists(), f"{name} not moved aside"
            aside = list(tmp_path.glob(f"{name}.corrupt-*"))
            assert len(aside) == 1, name
        errors = [t for t in texts if "moved to" in t]
        assert len(errors) == 3, texts  # one clear message per damaged file
        assert not list(tmp_path.glob(".*.tmp"))
        # and the vehicle still writes fresh files
        reg.set("MIS_TAKEOFF_ALT", 2.75)
        v.services.params.saver.save_now()
        assert load_sealed_yaml(tmp_path / "params.yaml")["MIS_TAKEOFF_ALT"] == 2.75
    finally:
        v.stop()


def test_sound_files_restore_everything(tmp_path):
    _good_state(tmp_path)
    v, texts = _services(tmp_path)
    try:
        assert v.parts.registry.get("MIS_TAKEOFF_ALT") == 3.25
        assert len(v.services.missions.store.lists[PLAN]) == 4
        assert len(v.services.missions.store.lists[RALLY]) == 1
        assert v.services.signing.key == bytes(range(1, 33))
        assert not [t for t in texts if "moved to" in t]
    finally:
        v.stop()


def test_damaged_signing_file_alone(tmp_path):
    p = tmp_path / "s.json"
    SigningState(p, bytes(range(32)))
    raw = p.read_bytes()
    p.write_bytes(raw.replace(b'"key": "00', b'"key": "01'))
    with pytest.raises(CorruptFile):
        from autopilot.mavlink.storage import load_sealed
        load_sealed(p)
    st = SigningState(p)
    assert not st.enabled and "checksum" in st.problem


# ---------------------------------------------------------------------- the restart flies
def test_sitl_restart_on_killed_state_flies_the_saved_mission(tmp_path):
    from gcs_tools.client import VehicleClient

    n = pick_instance(70)
    ep = sitl_endpoints(n)
    state = tmp_path / "coax-state"
    state.mkdir()
    pf, mf = state / f"params-{ep.sysid}.yaml", state / f"missions-{ep.sysid}.json"
    ctx = mp.get_context("fork")
    ready = ctx.Event()
    p = ctx.Process(target=_writer, args=(str(pf), str(mf), 0, ready), daemon=True)
    p.start()
    assert ready.wait(30)
    time.sleep(0.3)
    os.kill(p.pid, signal.SIGKILL)
    p.join(10)
    gp, gm = _generation_of_params(pf), _generation_of_mission(mf)
    assert gp is not None and gm is not None
    sitl = Proc(["-m", "sitl_tools.sitl", "--speed", "4", "--instance", str(n), *gcs_port_args(n),
                 "--log-dir", str(tmp_path / "logs")], str(tmp_path / "sitl.log"), cwd=str(tmp_path))
    try:
        sitl.wait_text("GCS link", 30)
        with VehicleClient(f"udpin:127.0.0.1:{ep.gcs_remote}", ep.sysid, timeout=10) as c:
            c.connect(15)
            assert c.param_get("MIS_TAKEOFF_ALT") == pytest.approx(gen_values(gp)["MIS_TAKEOFF_ALT"], abs=1e-6)
            items = c.mission_download()
            assert len(items) == 4
            c.param_set("COM_DISARM_PRFLT", -1.0)
            for _ in range(20):
                try:
                    c.arm()
                    break
                except Exception:
                    c.pump(0.5)
            c.mission_start()
            c.wait_until(lambda tm: tm.armed, 20, "armed in the mission")
            c.wait_until(lambda tm: not tm.armed, 120, "landed and disarmed at the end")
            assert c.tm.mission_seq >= 3
    finally:
        stop_all(sitl)
    log = sitl.text()
    assert "moved to" not in log and "Traceback" not in log
