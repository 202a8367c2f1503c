"""Hover on the EKF with a sensor profile, per seed: the horizontal estimate error against the
σ the filter reports, and the vertical estimate error (docs/model.md#field-sensors).

Why: the `field` sensors are meant to show where the estimator is overconfident (issue 29);
this prints the figures, measured, for any profile beside `field`.

    python bench/field_hover.py                       # field, seeds 0..5, 30 s of hover
    python bench/field_hover.py --sensors standard --seeds 10 --hover 20
"""

from __future__ import annotations

import argparse
import math
import os
import statistics as st
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests"))  # the lockstep in-process loop of the tests

from support.flight import Flight  # noqa: E402

from autopilot.commander import FlightMode  # noqa: E402


def hover(profile: str, seed: int, seconds: float) -> tuple[float, float, float]:
    """(horizontal error RMS, mean reported horizontal σ, mean vertical error) [m]."""
    suite = "field" if profile.startswith("field") else "realistic"
    f = Flight({"seed": seed, "sensors": {"suite": suite, "gps": profile}}, estimator="ekf")
    c = f.cmdr
    f.run(1.8)
    for _ in range(40):
        if c.arm().accepted:
            break
        f.run(0.5)
    assert c.armed, f.events[-3:]
    assert c.takeoff(2.0).accepted
    f.until(lambda: c.mode is FlightMode.HOLD, 30.0)
    es = f.ap.estimator.status
    eh: list[float] = []
    sig: list[float] = []
    ev: list[float] = []

    def each(fl: Flight) -> None:
        m, p = fl.ap.measurement, fl.sim.pos
        eh.append(math.hypot(m.pos[0] - p[0], m.pos[1] - p[1]))
        sig.append(es.pos_horiz_accuracy)
        ev.append(m.pos[2] - p[2])

    f.run(seconds, each=each)
    return math.sqrt(st.mean(e * e for e in eh)), st.mean(sig), st.mean(ev)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sensors", default="field", help="sensor profile (default field)")
    p.add_argument("--seeds", type=int, default=6, help="seeds 0..N-1 (default 6)")
    p.add_argument("--hover", type=float, default=30.0, help="seconds of hover measured (default 30)")
    a = p.parse_args()
    rows = []
    for seed in range(a.seeds):
        r = hover(a.sensors, seed, a.hover)
        rows.append(r)
        print(f"seed {seed}: horizontal error RMS {r[0]:.3f} m, reported σ {r[1]:.3f} m, "
              f"vertical error mean {r[2]:+.3f} m", flush=True)
    h = [r[0] for r in rows]
    s = [r[1] for r in rows]
    v = [r[2] for r in rows]
    print(f"{a.sensors}: horizontal error RMS {st.mean(h):.2f} m (seeds {min(h):.2f}..{max(h):.2f}), "
          f"reported σ {st.mean(s):.3f} m ({st.mean(h) / st.mean(s):.1f}x), "
          f"vertical error mean {st.mean(v):+.2f} m ({min(v):+.2f}..{max(v):+.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
