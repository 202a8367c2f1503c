"""Does the simulated receiver's eph / epv tell the truth about its own error? (docs/estimation.md,
"Consistency"): the receiver of a profile alone (no physics), at rest at home, per axis the RMS
of its position error against the eph / epv it reports, with and without the multipath bursts
it does not report.

    python bench/gps_eph_truth.py                 # field, 4 h of fixes, seeds 1..4
    python bench/gps_eph_truth.py --profile standard --hours 2
"""

from __future__ import annotations

import argparse
import math
import statistics as st

from simlink.home import DEFAULT_HOME
from vehicle_sim.geodesy import LocalToGlobal
from vehicle_sim.gps import GpsReceiver
from vehicle_sim.rng import NormalStream, stream
from vehicle_sim.sim_config import load_config


def errors(profile: str, seed: int, hours: float) -> tuple[list[float], float, float, int]:
    """(per-axis error RMS [x, y, z] m, mean eph, mean epv, multipath bursts) of one receiver."""
    suite = "field" if profile.startswith("field") else "realistic"
    cfg = load_config({"seed": seed, "sensors": {"suite": suite, "gps": profile}})
    gc = cfg.sensor_suite.gps
    rx = GpsReceiver(gc, 1, 0, DEFAULT_HOME,
                     {k: NormalStream(seed, f"sensors.gps.{k}") for k in ("white", "markov", "vel")},
                     stream(seed, "sensors.gps.events") if gc.field_events else None)
    to_g = LocalToGlobal(*DEFAULT_HOME)
    lat0, lon0, alt0 = to_g((0.0, 0.0, 0.0))
    m_lat = 1.0 / (to_g((1.0, 0.0, 0.0))[0] - lat0)  # metres north per degree, locally
    m_lon = 1.0 / (to_g((0.0, 1.0, 0.0))[1] - lon0)  # metres west per degree (negative)
    n = int(hours * 3600.0 * gc.rate_hz)
    s2 = [0.0, 0.0, 0.0]
    eph = epv = 0.0
    for k in range(n):
        rx.push(k, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        rx.release(k)
        f = rx.gps
        assert f is not None
        e = ((f.lat_e7 * 1e-7 - lat0) * m_lat, (f.lon_e7 * 1e-7 - lon0) * m_lon, f.alt_mm * 1e-3 - alt0)
        for i in range(3):
            s2[i] += e[i] * e[i]
        eph += f.eph
        epv += f.epv
    return [math.sqrt(x / n) for x in s2], eph / n, epv / n, rx.bursts


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--profile", default="field")
    p.add_argument("--hours", type=float, default=4.0)
    p.add_argument("--seeds", type=int, default=4)
    a = p.parse_args()
    rows = [errors(a.profile, s, a.hours) for s in range(1, a.seeds + 1)]
    for s, (rms, eph, epv, b) in enumerate(rows, 1):
        print(f"seed {s}: error RMS x {rms[0]:.3f} y {rms[1]:.3f} z {rms[2]:.3f} m; eph {eph:.3f} epv {epv:.3f}; "
              f"{b} multipath bursts")
    h = [r[0][i] for r in rows for i in (0, 1)]
    print(f"{a.profile}: horizontal per-axis error RMS {st.mean(h):.3f} ± {st.stdev(h):.3f} m over "
          f"{len(h)} axis-runs of {a.hours:g} h against eph {rows[0][1]:.3f} m; vertical "
          f"{st.mean(r[0][2] for r in rows):.3f} m against epv {rows[0][2]:.3f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
