"""Paper-style PNG figures from a per-tick flight table (a CSV flight log or a run's columns).

Why one module: `coax-gcs log plot FILE` (any autopilot flight log), `coax-sitl run --out` and
`coax-sitl reproduce` (the paper's Figs. 3–11) draw the same quantities the paper shows:
position against the reference per axis, the desired roll/pitch φd, θd from eq. (34), the
actuators Ω1, Ω2, δcx, δcy, and the FTDO estimates ϑ1, ϑ2 against the disturbance the simulator
injected (when the table carries the truth columns of `sitl_tools.metrics.TRUTH_COLUMNS`).

matplotlib runs on the Agg backend (files only, no display needed).
"""

from __future__ import annotations

import csv
import logging
import os
from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib

from gcs_tools.flight_csv import open_flight_csv, stem

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

log = logging.getLogger(__name__)

AX = ("x", "y", "z")
Table = Mapping[str, Sequence[Any]]
MAX_POINTS = 6000


def read_table(csv_path: str) -> dict[str, list]:
    """A flight-log CSV or .csv.gz (header row, numbers; the `mode` column stays text) as columns."""
    with open_flight_csv(csv_path) as fh:
        rd = csv.reader(fh)
        try:
            header = next(rd)
        except StopIteration:
            raise ValueError(f"{csv_path}: empty file") from None
        if "t" not in header:
            raise ValueError(f"{csv_path}: not a flight log (no 't' column in the header)")
        cols: list[list] = [[] for _ in header]
        for r in rd:
            if len(r) != len(header):  # a log cut by a crash may end mid-line
                continue
            for i, v in enumerate(r):
                try:
                    cols[i].append(float(v))
                except ValueError:
                    cols[i].append(v)
    return dict(zip(header, cols, strict=True))


def _thin(tab: Table) -> tuple[dict[str, list], int]:
    n = len(tab["t"])
    k = max(1, n // MAX_POINTS)
    return {c: list(v[::k]) for c, v in tab.items()}, k


def _save(fig: Any, path: str) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _pos_source(tab: Table) -> str:
    return "true_pos" if "true_pos_x" in tab else "pos"


def fig_position(tab: Table, path: str, title: str = "") -> str:
    """Position against the reference, one panel per axis (paper Figs. 3, 4, 7)."""
    src = _pos_source(tab)
    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for i, a in enumerate(AX):
        axs[i].plot(tab["t"], tab[f"ref_pos_{a}"], "k--", lw=1.0, label=f"{a}d")
        axs[i].plot(tab["t"], tab[f"{src}_{a}"], lw=1.2, label=a)
        axs[i].set_ylabel(f"{a} [m]")
        axs[i].grid(alpha=0.3)
        axs[i].legend(loc="best", fontsize=8)
    axs[-1].set_xlabel("t [s]")
    axs[0].set_title(title or "position vs reference")
    return _save(fig, path)


def fig_attitude_d(tab: Table, path: str, title: str = "") -> str:
    """Desired roll and pitch φd, θd (eq. 34 after the command filter; paper Figs. 5, 8)."""
    fig, axs = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for i, (c, m, sym) in enumerate((("roll_d", "roll", "φ"), ("pitch_d", "pitch", "θ"))):
        axs[i].plot(tab["t"], tab[m], color="0.7", lw=0.8, label=f"{sym} (measured)")
        axs[i].plot(tab["t"], tab[c], lw=1.2, label=f"{sym}d")
        axs[i].set_ylabel(f"{sym} [rad]")
        axs[i].grid(alpha=0.3)
        axs[i].legend(loc="best", fontsize=8)
    axs[-1].set_xlabel("t [s]")
    axs[0].set_title(title or "desired roll and pitch")
    return _save(fig, path)


def fig_actuators(tab: Table, path: str, title: str = "") -> str:
    """Rotor speeds Ω1, Ω2 and swashplate tilts δcx, δcy as commanded (paper Figs. 6, 9)."""
    fig, axs = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    spec = (("omega1_cmd", "Ω1 [rad/s]"), ("omega2_cmd", "Ω2 [rad/s]"),
            ("delta_cx_cmd", "δcx [rad]"), ("delta_cy_cmd", "δcy [rad]"))
    for ax, (c, lab) in zip(axs.flat, spec, strict=True):
        ax.plot(tab["t"], tab[c], lw=0.9)
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    for ax in axs[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(title or "actuator commands")
    return _save(fig, path)


def fig_estimates(tab: Table, path: str, title: str = "") -> str:
    """ϑ1 against F̄ext [m/s²] and ϑ2 against Γ̄ext [rad/s²] per axis (truth columns needed)."""
    fig, axs = plt.subplots(3, 2, figsize=(10, 7), sharex=True)
    for i, a in enumerate(AX):
        for j, (est, true, unit) in enumerate((("theta1", "fbar", "m/s²"), ("theta2", "gbar", "rad/s²"))):
            ax = axs[i][j]
            ax.plot(tab["t"], tab[f"{true}_{a}"], "k--", lw=1.0, label="injected")
            ax.plot(tab["t"], tab[f"{est}_{a}"], lw=1.0, label=f"ϑ{j + 1},{a}")
            ax.set_ylabel(f"{a} [{unit}]")
            ax.grid(alpha=0.3)
            ax.legend(loc="best", fontsize=7)
    axs[0][0].set_title("ϑ1 vs F̄ext")
    axs[0][1].set_title("ϑ2 vs Γ̄ext (lumped: includes the ΔJ mismatch)")
    for ax in axs[-1]:
        ax.set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_table(tab: Table, out_dir: str, prefix: str = "flight", title: str = "") -> list[str]:
    """The standard figures of one flight; returns the PNG paths."""
    os.makedirs(out_dir, exist_ok=True)
    t, _k = _thin(tab)
    base = os.path.join(out_dir, prefix)
    paths = [
        fig_position(t, base + "_position.png", title),
        fig_attitude_d(t, base + "_attitude_d.png", title),
        fig_actuators(t, base + "_actuators.png", title),
    ]
    if "fbar_x" in t:
        paths.append(fig_estimates(t, base + "_estimates.png", title))
    return paths


def plot_flight_log(csv_path: str, out_dir: str) -> list[str]:
    """Figures of a CSV or ULog flight log (`coax-gcs log plot FILE`); returns the PNG paths."""
    if csv_path.endswith(".ulg"):
        from gcs_tools.ulog_table import read_ulog_table

        tab = read_ulog_table(csv_path)
    else:
        tab = read_table(csv_path)
    missing = [c for c in ("ref_pos_x", "pos_x", "roll_d", "omega1_cmd") if c not in tab]
    if missing:
        raise ValueError(f"{csv_path}: missing flight-log columns {', '.join(missing)}")
    if not tab["t"]:
        raise ValueError(f"{csv_path}: no rows")
    prefix = stem(os.path.basename(csv_path))
    return plot_table(tab, out_dir, prefix, title=prefix)


__all__ = ["fig_actuators", "fig_attitude_d", "fig_estimates", "fig_position", "plot_flight_log",
           "plot_table", "read_table"]
