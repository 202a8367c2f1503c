"""`coax-sitl --sensors field` over real UDP (two processes, speed 0): the simulator models the
field sensors (docs/model.md#field-sensors), the autopilot flies them on its EKF: take off,
hover, land, disarm; the per-tick CSV's altitude (the true one when the CSV has it) says it flew."""

from __future__ import annotations

from support.sitl_support import Proc, column, flight_csvs, gcs_port_args, pick_instance, read_csv

SCRIPT = "t=2.1 arm; t=2.5 takeoff 2; t=16 land; t=28 quit"


def test_field_sensors_take_off_hover_land_on_the_ekf(tmp_path):
    n = pick_instance(155)
    pr = Proc(["-m", "sitl_tools.sitl", "--speed", "0", "--instance", str(n), *gcs_port_args(n),
               "--log-dir", str(tmp_path / "logs"), "--sensors", "field", "--csv", "--script", SCRIPT],
              str(tmp_path / "sitl.log"), cwd=str(tmp_path))
    try:
        rc = pr.wait(180)
    finally:
        pr.kill()
    out = pr.text()
    assert rc == 0, out[-3000:]
    assert "sensors field" in out and "simulated sensors: field" in out
    csvs = flight_csvs(str(tmp_path / "logs"))
    assert len(csvs) == 1, out[-2000:]
    h, rows = read_csv(csvs[0])
    truth = "true_pos_z" in h  # the CSV's pos_* are the estimate the loop flew on
    t, z, armed = column(h, rows, "t"), column(h, rows, "true_pos_z" if truth else "pos_z"), column(h, rows, "armed")
    hover = [zi for ti, zi in zip(t, z, strict=True) if 10.0 <= ti <= 15.0]
    # the field barometer's prop-wash reads high: the vehicle hovers a few decimetres low
    assert hover and 1.2 < min(hover) and max(hover) < 2.6, (min(hover), max(hover))
    assert armed[-1] == 0 and z[-1] < (0.05 if truth else 0.3), (truth, z[-1])
