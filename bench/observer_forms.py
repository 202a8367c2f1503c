"""The paper's error-form FTDOs against our velocity-form FTDOs, on the same flights.

Why: `autopilot/control/observers.py` runs both observers in the velocity form (x̂ = υ̂, ŵ),
which equals the paper's error form (δ̂2, δ̂4) only when the measurement is exact. With case c's
noise the error form also sees K1 × position noise (through ρ1) and K3 × attitude noise (through
ρ3). This script flies a scenario with each form (same seed, same noise samples) and prints the
tracking and estimation figures side by side; docs/controller.md quotes its output.

    python bench/observer_forms.py                      # paper_b (no noise) and paper_c (noise)
    python bench/observer_forms.py --scenarios paper_c --duration 30

The error form is implemented here only (a bench tool, not flight code): a subclass of the
`ftdo` controller whose two observers integrate the paper's equations
    δ̂̇2 = (Tz/m)R(η)e3 − g e3 − Ψ1 + ϑ1,   δ̃2 = δ2 − δ̂2
    δ̂̇4 = M⁻¹(Γa − Cw) − ρ̇3 + ϑ2,          δ̃4 = δ4 − δ̂4
with ϑ = λa sig^σ1(δ̃) + λb I, İ = sig^σ2(δ̃), δ̂(0) = δ(0), I(0) = 0, explicit Euler with the
tick dt, the same anti-windup freeze, fed with the same achieved thrust and torque.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from autopilot.control import registry  # noqa: E402
from autopilot.control.ftdo import FtdoController  # noqa: E402
from sitl_tools.runner import run_scenario  # noqa: E402
from sitl_tools.scenario import find_scenario, load_scenario_file  # noqa: E402

Vec3 = tuple[float, float, float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)


def _sig(x: float, s: float) -> float:
    return x**s if x > 0.0 else (-((-x) ** s) if x < 0.0 else 0.0)


class _ErrorFormFTDO:
    """The paper's FTDO on a backstepping error δ; `_error` gives (δ, Ψ-part) for this tick."""

    def __init__(self, ctl: ErrorFormFtdoController, lam_a: Sequence[float], lam_b: Sequence[float],
                 sigma1: float) -> None:
        self.ctl = ctl
        self.set_gains(lam_a, lam_b, sigma1)
        self.dh: Vec3 | None = None
        self.I: Vec3 = ZERO3
        self.theta: Vec3 = ZERO3
        self._e: Vec3 = ZERO3

    def set_gains(self, lam_a: Sequence[float], lam_b: Sequence[float], sigma1: float) -> None:
        self._la = tuple(float(v) for v in lam_a)
        self._lb = tuple(float(v) for v in lam_b)
        self.sigma1 = float(sigma1)
        self.sigma2 = 2.0 * self.sigma1 - 1.0

    def reset(self, x: Vec3) -> None:
        self.dh = None  # δ̂(0) = δ(0), set at the first estimate
        self.I = ZERO3
        self.theta = ZERO3

    def _error(self, x: Vec3) -> Vec3:
        raise NotImplementedError

    def _drift(self) -> Vec3:
        """Ψ1 (translational) or ρ̇3 (rotational) of this tick."""
        raise NotImplementedError

    def estimate(self, x: Vec3) -> Vec3:
        d = self._error(x)
        if self.dh is None:
            self.dh = d
        e = tuple(d[i] - self.dh[i] for i in range(3))
        self._e = e  # type: ignore[assignment]
        s1 = self.sigma1
        self.theta = tuple(self._la[i] * _sig(e[i], s1) + self._lb[i] * self.I[i]
                           for i in range(3))  # type: ignore[assignment]
        return self.theta

    def integrate(self, dt: float, f: Vec3, err: Vec3, freeze=(False, False, False)) -> None:
        assert self.dh is not None
        drift = self._drift()
        self.dh = tuple(self.dh[i] + dt * (f[i] - drift[i] + self.theta[i]) for i in range(3))  # type: ignore[assignment]
        s2 = self.sigma2
        self.I = tuple(self.I[i] if freeze[i] else self.I[i] + dt * _sig(self._e[i], s2)
                       for i in range(3))  # type: ignore[assignment]


class _Translational(_ErrorFormFTDO):
    def _error(self, x: Vec3) -> Vec3:
        pos, _eta, ref = self.ctl.ctx
        k1 = self.ctl._K1
        # δ2 = υ − ρ1, ρ1 = ξ̇d − K1(ξ − ξd);  Ψ1 = ξ̈d + K1(ξ̇d − υ)
        d2 = tuple(x[i] - (ref.vel[i] - k1[i] * (pos[i] - ref.pos[i])) for i in range(3))
        self._psi1 = tuple(ref.acc[i] + k1[i] * (ref.vel[i] - x[i]) for i in range(3))
        return d2  # type: ignore[return-value]

    def _drift(self) -> Vec3:
        return self._psi1  # type: ignore[return-value]


class _Rotational(_ErrorFormFTDO):
    def _error(self, x: Vec3) -> Vec3:
        _pos, eta, ref = self.ctl.ctx
        filt = self.ctl.filter  # not advanced yet this tick: x1 = ηd, x2 = η̇d
        k3 = self.ctl._K3
        eta_d = (filt.a0, filt.a1, ref.yaw)
        self._deta_d = (filt.v0, filt.v1, ref.yaw_rate)
        d3 = [eta[i] - eta_d[i] for i in range(3)]
        d3[2] = (d3[2] + math.pi) % (2.0 * math.pi) - math.pi
        self._w = x
        # δ4 = w − ρ3, ρ3 = η̇d − K3 δ3
        return tuple(x[i] - (self._deta_d[i] - k3[i] * d3[i]) for i in range(3))  # type: ignore[return-value]

    def _drift(self) -> Vec3:
        # ρ̇3 = η̈d − K3(w − η̇d); η̈d of this tick is in the controller's scratch (roll, pitch)
        s = self.ctl._s
        dd = (s[13], s[14], self.ctl.ctx[2].yaw_acc)
        k3 = self.ctl._K3
        return tuple(dd[i] - k3[i] * (self._w[i] - self._deta_d[i]) for i in range(3))  # type: ignore[return-value]


class ErrorFormFtdoController(FtdoController):
    """`ftdo` with the paper's error-form observers (bench only)."""

    def _make_observers(self, g):
        s1 = float(g["sigma1"])
        return (_Translational(self, g["lambda0"], g["lambda1"], s1),
                _Rotational(self, g["lambda2"], g["lambda3"], s1))

    def _control(self, dt, pos, vel, eta, rates, ref):
        self.ctx = (pos, eta, ref)
        return super()._control(dt, pos, vel, eta, rates, ref)


def fly(name: str, form: str, duration: float | None):
    original = registry._CLASSES["ftdo"]
    if form == "error":
        registry._CLASSES["ftdo"] = ErrorFormFtdoController
    try:
        scn = load_scenario_file(find_scenario(name))
        if duration is not None:
            from dataclasses import replace
            scn = replace(scn, duration=duration)
        return run_scenario(scn, plots=False)
    finally:
        registry._CLASSES["ftdo"] = original


def _rms(v: Sequence[float]) -> float:
    return math.sqrt(sum(x * x for x in v) / len(v)) if v else float("nan")


def summarize(res, t0: float) -> dict[str, float]:
    tab = res.table()
    idx = [i for i, t in enumerate(tab["t"]) if t >= t0]
    after10 = [i for i, t in enumerate(tab["t"]) if t >= 10.0]
    out: dict[str, float] = {}
    for ax in "xyz":
        e = [tab[f"true_pos_{ax}"][i] - tab[f"ref_pos_{ax}"][i] for i in idx]
        out[f"rms_{ax}_mm"] = 1e3 * _rms(e)
        out[f"th1_err_{ax}"] = _rms([tab[f"theta1_{ax}"][i] - tab[f"fbar_{ax}"][i] for i in idx])
        th = [tab[f"theta1_{ax}"][i] for i in idx]
        mean = sum(th) / len(th)
        # tick-to-tick jitter of ϑ1: the noise the observer passes on to the command
        out[f"th1_jit_{ax}"] = _rms([th[k + 1] - th[k] for k in range(len(th) - 1)])
        out[f"th1_mean_{ax}"] = mean
    out["peak_after_10s_m"] = max(
        math.sqrt(sum((tab[f"true_pos_{a}"][i] - tab[f"ref_pos_{a}"][i]) ** 2 for a in "xyz"))
        for i in after10)
    out["dcx_std_rad"] = _rms([tab["delta_cx_cmd"][i] for i in idx])
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=["paper_b", "paper_c"])
    ap.add_argument("--duration", type=float, default=None, help="override the scenario duration [s]")
    ap.add_argument("--from", dest="t0", type=float, default=15.0, help="start of the RMS window [s]")
    args = ap.parse_args(argv)
    for name in args.scenarios:
        rows = {form: summarize(fly(name, form, args.duration), args.t0) for form in ("velocity", "error")}
        print(f"\n{name} (RMS from {args.t0:g} s)")
        print(f"{'':28s} {'velocity form':>22s} {'error form':>22s}")
        for label, keys, fmt in (
            ("tracking RMS x/y/z [mm]", ("rms_x_mm", "rms_y_mm", "rms_z_mm"), "{:.2f}"),
            ("peak error after 10 s [m]", ("peak_after_10s_m",), "{:.3f}"),
            ("RMS ϑ1 − F̄ext x/y/z [m/s²]", ("th1_err_x", "th1_err_y", "th1_err_z"), "{:.3f}"),
            ("ϑ1 tick-to-tick x/y/z", ("th1_jit_x", "th1_jit_y", "th1_jit_z"), "{:.4f}"),
            ("RMS δcx command [rad]", ("dcx_std_rad",), "{:.4f}"),
        ):
            cells = [" / ".join(fmt.format(rows[f][k]) for k in keys) for f in ("velocity", "error")]
            print(f"{label:28s} {cells[0]:>22s} {cells[1]:>22s}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
