"""Pieces of the SITL without processes: flight scripts, tick statistics, flight logs, the loop core."""

from __future__ import annotations

import gzip
import math
import os

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink
from support.sitl_support import read_csv

from autopilot.app import build_autopilot
from autopilot.flightlog import FlightLog
from autopilot.flightscript import ScriptError, load_script, parse_script
from autopilot.loop import ROW_COLUMNS, TickStats
from simlink.actuation import ActuatorDecoder, ActuatorEncoder
from simlink.measurement import MeasurementDecoder
from sitl_tools.inprocess import run_inprocess
from vehicle_sim.server import SimLinkCore
from vehicle_sim.sim_config import load_sim_config
from vehicle_sim.simulator import Simulator


def test_script_parsing_and_errors(tmp_path):
    cmds = parse_script("t=0.5 takeoff 2; t=0 arm\n t=8 goto 1 -1 2 90; t=15 land # c")
    assert [(c.t, c.verb, c.args) for c in cmds] == [
        (0.0, "arm", ()), (0.5, "takeoff", (2.0,)), (8.0, "goto", (1.0, -1.0, 2.0, 90.0)),
        (15.0, "land", ())]
    for bad, msg in (("t=1 fly", "unknown command 'fly'"), ("arm", "must start with t="),
                     ("t=x arm", "bad time"), ("t=1 goto 1 2", "goto takes 3..4"),
                     ("t=-1 arm", "t must be a number ≥ 0"), ("t=1 takeoff high", "not a number"),
                     ("t=1 arm now", "only 'force'")):
        with pytest.raises(ScriptError, match=msg):
            parse_script(bad)
    f = tmp_path / "flight.yaml"
    f.write_text("- {t: 0, cmd: arm}\n- {t: 1, cmd: takeoff, args: [3]}\n")
    assert [c.verb for c in load_script(str(f))] == ["arm", "takeoff"]
    f.write_text("- {t: 0, command: arm}\n")
    with pytest.raises(ScriptError, match=r"flight.yaml: command 1: expected keys"):
        load_script(str(f))


def test_tick_stats_lateness_and_missed_ticks():
    st = TickStats(0.002, speed=1.0)
    # ticks due every 2 ms; the third arrives 0.5 ms late, the fifth 3 ms late (a missed deadline)
    walls = [10.000, 10.002, 10.0045, 10.006, 10.011]
    for k, w in enumerate(walls):
        st.start(k * 0.002, w)
        st.finish(w + 0.0001)
    assert st.ticks == 5 and st.missed == 1
    assert st.lateness == pytest.approx(0.003)
    assert st.lateness_max == pytest.approx(0.003)
    assert st.compute_max == pytest.approx(0.0001)
    unpaced = TickStats(0.002, speed=0.0)
    unpaced.start(0.0, 1.0)
    assert math.isnan(unpaced.lateness) and unpaced.missed == 0


def test_flight_log_that_cannot_be_created_does_not_stop_the_flight(tmp_path, caplog):
    """An unwritable log directory (here a path under a regular file: ENOTDIR, for root too):
    arming logs one error and the flight goes on unrecorded; the next flight tries again."""
    blocker = tmp_path / "file"
    blocker.write_text("x")
    fl = FlightLog(str(blocker / "logs"), sysid=3, columns=("t", "mode", "armed"), csv=True)
    for k in range(5):
        fl.on_tick((0.1 * k, "HOLD", 1), armed=True, wall=0.3 * k)
        fl.tap(b"\xfd")
    assert fl.active and fl.errors_opening == 1 and fl.paths == []
    assert sum("flight logs not written" in r.message for r in caplog.records) == 1
    fl.on_tick((0.6, "HOLD", 0), armed=False, wall=2.0)  # disarmed: the flight ends
    assert not fl.active
    fl.log_dir = str(tmp_path / "logs")  # room again: the next flight is recorded
    fl.on_tick((1.0, "HOLD", 1), armed=True, wall=3.0)
    assert fl.active and fl.paths and os.path.exists(fl.paths[0][1])
    fl.close()


def test_flight_log_opens_at_arming_and_closes_at_disarming(tmp_path):
    fl = FlightLog(str(tmp_path), sysid=3, columns=("t", "mode", "armed"), flush_s=0.5,
                   csv=True)
    hb = mavlink.MAVLink_heartbeat_message(2, 0, 0, 0, 0, 3).pack(mavlink.MAVLink(None, 3, 1))
    fl.on_tick((0.0, "HOLD", 0), armed=False, wall=0.0)
    fl.tap(hb)  # not in flight: not logged
    assert not fl.active and not os.listdir(tmp_path)
    fl.on_tick((0.1, "HOLD", 1), armed=True, wall=0.0)
    fl.tap(hb)
    fl.on_tick((0.2, "TAKEOFF", 1), armed=True, wall=0.2)
    (csv_path, tlog_path) = fl.paths[0]
    fl.drain()
    assert os.path.getsize(csv_path) == 0  # buffered: nothing written before flush_s
    fl.on_tick((0.3, "TAKEOFF", 1), armed=True, wall=0.6)  # ≥ flush_s later: flushed
    fl.drain()
    h, rows = read_csv(csv_path)
    assert h == ["t", "mode", "armed"] and len(rows) == 3
    m = mavutil.mavlink_connection(tlog_path).recv_match()
    assert m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 3
    fl.on_tick((0.4, "LAND", 0), armed=False, wall=0.7)  # disarm: last row, then closed
    assert not fl.active
    fl.drain()
    _, rows = read_csv(csv_path)
    assert rows[-1] == ["0.4", "LAND", "0"]
    fl.on_tick((0.5, "HOLD", 1), armed=True, wall=1.0)
    assert len(fl.paths) == 2 and fl.paths[1][0] != csv_path
    fl.close()


def test_compressed_csv_is_the_same_text_readable_before_and_after_closing(tmp_path):
    """`csv_gzip` (`--csv-gz`): one gzip stream, sync-flushed at every flush, so it decompresses
    up to the last flush without the trailer (a killed autopilot's file) and, once closed, is
    byte for byte the plain CSV of the same ticks, as gzip(1) and `gzip.open` read it."""
    ticks = [((0.1 + 0.1 * k, "TAKEOFF", 1), True, 0.3 * k) for k in range(20)]
    ticks.append(((2.1, "LAND", 0), False, 6.0))
    logs = {}
    for gz in (False, True):
        d = tmp_path / ("gz" if gz else "plain")
        fl = FlightLog(str(d), sysid=3, columns=("t", "mode", "armed"), csv=not gz, csv_gzip=gz)
        for row, armed, wall in ticks[:10]:
            fl.on_tick(row, armed=armed, wall=wall)
        fl.drain()
        (path, _tlog) = fl.paths[0]
        assert path.endswith(".csv.gz" if gz else ".csv")
        assert sorted(os.listdir(d)) == sorted(os.path.basename(p) for p in fl.paths[0])  # + .tlog
        h, rows = read_csv(path)  # in flight: no gzip trailer yet, every flushed row readable
        assert h == ["t", "mode", "armed"] and 7 <= len(rows) <= 10
        assert all(len(r) == 3 for r in rows) and rows[0] == ["0.1", "TAKEOFF", "1"]
        for row, armed, wall in ticks[10:]:
            fl.on_tick(row, armed=armed, wall=wall)
        fl.close()
        logs[gz] = path
    with gzip.open(logs[True], "rb") as fh:
        text = fh.read()  # the trailer is there: the standard reader takes it whole
    with open(logs[False], "rb") as fh:
        assert text == fh.read()
    assert os.path.getsize(logs[True]) < len(text)
    assert read_csv(logs[True]) == read_csv(logs[False])


def test_core_answers_a_resent_exchange_without_ticking_again():
    parts = build_autopilot(script="t=0 arm; t=0.01 takeoff 1")
    core = parts.core
    sim_core = SimLinkCore(Simulator(load_sim_config()))
    dec, enc = MeasurementDecoder(), ActuatorEncoder()
    answers = []
    data = sim_core.measurement(force_state=True)
    for _ in range(600):
        m = dec.decode(data)
        u = core.on_measurement(m, 0.0)
        assert core.after_tick(0.0) is not None
        again = core.on_measurement(dec.decode(sim_core.measurement(force_state=True)), 0.0)
        assert again == u and core.after_tick(0.0) is None  # same answer, no second tick
        answers.append(u)
        data = sim_core.exchange(enc.encode(m.time_usec, *u))
    assert core.stats.ticks == 600 and answers[-1][4]  # armed
    assert max(a[1] for a in answers) > 0.5  # spooled up
    fr, _ = ActuatorDecoder().decode(enc.encode(0, *answers[-1]))
    assert fr.armed


def test_in_process_rows_match_the_columns_and_motors_stay_off_while_disarmed():
    res = run_inprocess(1.0, "t=0.5 arm")
    assert len(res.rows) == 500 and all(len(r) == len(ROW_COLUMNS) for r in res.rows)
    i_u = res.columns.index("u0")
    i_armed = res.columns.index("armed")
    for r in res.rows:
        if not r[i_armed]:
            assert r[i_u:i_u + 4] == (0.0, 0.0, 0.0, 0.0)
    assert res.rows[-1][i_armed] == 1
    assert res.sim_time == pytest.approx(1.0)


def test_coax_sitl_passes_state_dir_mavlink_and_signing_key_to_the_autopilot():
    import argparse

    from simlink.ports import endpoints
    from sitl_tools.launcher import Launcher, add_start_arguments

    p = argparse.ArgumentParser()
    add_start_arguments(p)
    a = p.parse_args(["--state-dir", "/tmp/st", "--mavlink", "udp:127.0.0.1:15000",
                      "--mavlink", "udpin:0.0.0.0:15001", "--signing-key", "/tmp/key",
                      "--signing-trusted", "gcs", "--signing-trusted", "udpin:0.0.0.0:15001"])
    spawned = {}

    class Capture(Launcher):
        def _spawn(self, name, module, extra):
            spawned[name] = extra

    Capture(a, endpoints(0)).start()
    ap = spawned["coax-autopilot"]
    assert ap[ap.index("--state-dir") + 1] == "/tmp/st"
    assert [ap[i + 1] for i, x in enumerate(ap) if x == "--mavlink"] == [
        "udp:127.0.0.1:15000", "udpin:0.0.0.0:15001"]
    assert ap[ap.index("--signing-key") + 1] == "/tmp/key"
    assert "--signing-key" not in spawned["coax-sim"]
    assert [ap[i + 1] for i, x in enumerate(ap) if x == "--signing-trusted"] == [
        "gcs", "udpin:0.0.0.0:15001"]
    # the simulator serves the autopilot's port only (docs/architecture.md)
    sim = spawned["coax-sim"]
    port = sim[sim.index("--autopilot-port") + 1]
    assert ap[ap.index("--sim-local-port") + 1] == port and 0 < int(port) < 65536


def test_take_events_hands_over_every_ticks_events_once():
    """The GCS services poll every few ticks: what they take must be every tick's events."""
    parts = build_autopilot(script="t=0 arm; t=0.2 takeoff 1; t=6 land")
    core = parts.core
    core.take_events()  # a consumer exists from here on
    per_tick: list = []
    taken: list = []
    k = [0]

    def on_row(_row: tuple) -> None:
        per_tick.extend(core.setpoint.events)
        k[0] += 1
        if k[0] % 7 == 0:
            taken.extend(core.take_events()[0])

    run_inprocess(14.0, parts=parts, keep_rows=False, on_row=on_row)
    taken.extend(core.take_events()[0])
    texts = [e.text for e in per_tick]
    assert "Take-off complete" in texts and "Landed" in texts
    assert [e.text for e in taken] == texts and core.take_events() == ((), ())
