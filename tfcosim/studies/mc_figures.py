"""Figures of the Monte Carlo study (:mod:`tfcosim.studies.montecarlo`):
histograms of the altitude errors after settling, the minimum clearance
against the speed, and the success rate by speed band, one colour per
system. Drawn on Agg figures (no pyplot state).
"""
from __future__ import annotations

from pathlib import Path
from typing import List, Mapping, Sequence, Tuple

import numpy as np

from ..plots.common import new_figure, save

__all__ = ["plot_montecarlo"]


def _figure(*grid, figsize):
    """A figure on the Agg canvas and its axes (``grid``: rows, columns)."""
    fig = new_figure(figsize=figsize)
    return fig, (fig.subplots(*grid) if grid else fig.subplots())


def _succeeded(r: Mapping[str, object]) -> bool:
    return bool(r.get("success"))


def plot_montecarlo(out: Path, by_sys: Mapping[str, Sequence[Mapping[str, object]]],
                    speed_range: Tuple[float, float], h_d: float, dpi: int = 80) -> List[Path]:
    """Write the three figures into ``out``; returns their paths.

    ``by_sys``: system name -> its rows (with ``success``: goal reached, no contact).
    """
    from tfcosim_physics.vehicle import HULL_RADIUS_M
    colors = {"three-sounder": "tab:green", "altimeter": "tab:red"}
    paths = []

    keys = (("max_error_below_m", "largest error below h_d, unsafe side (m)"),
            ("max_error_above_m", "largest error above h_d (m)"),
            ("rms_altitude_error_m", "RMS altitude error (m)"))
    fig, axs = _figure(1, 3, figsize=(13, 3.8))
    for ax, (key, label) in zip(axs, keys):
        vals = {name: [r[key] for r in rows if r.get("status") == "ok" and r.get(key) is not None]
                for name, rows in by_sys.items()}
        allv = [v for vs in vals.values() for v in vs]
        if not allv:
            continue
        bins = np.linspace(min(0.0, min(allv)), max(allv) + 1e-9, 26)
        for name, v in vals.items():
            if v:
                ax.hist(v, bins=bins, alpha=0.55, color=colors[name], label=f"{name} ({len(v)})")
        ax.set_xlabel(label + ", after settling")
    for ax in axs:
        ax.set_ylabel("runs")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(save(fig, out / "mc_error_hist.png", dpi))

    fig, ax = _figure(figsize=(7, 4.2))
    for name, rows in by_sys.items():
        ok = [r for r in rows if r.get("status") == "ok" and r.get("min_clearance_m") is not None]
        if ok:
            ax.scatter([r["speed_mps"] for r in ok], [r["min_clearance_m"] for r in ok], s=12,
                       color=colors[name], alpha=0.7, label=name)
    ax.axhline(HULL_RADIUS_M, color="k", ls="--", lw=0.8, label=f"contact ({HULL_RADIUS_M} m)")
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("min true altitude (m)")
    ax.set_title("clearance vs speed", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(save(fig, out / "mc_clearance_vs_speed.png", dpi))

    edges = np.linspace(*speed_range, 5)
    fig, axs = _figure(1, 2, figsize=(12, 3.8))
    width = (edges[1] - edges[0]) * 0.38
    crit = ((_succeeded, "success rate (goal reached, no contact)"),
            (lambda r: _succeeded(r) and (r.get("min_clearance_m") or 0.0) >= h_d / 2,
             f"success and min altitude ≥ h_d/2 ({h_d / 2:g} m)"))
    for ax, (fn, label) in zip(axs, crit):
        for j, (name, rows) in enumerate(by_sys.items()):
            rate, counts = [], []
            for a, b in zip(edges[:-1], edges[1:]):
                rr = [r for r in rows if a <= r["speed_mps"] < b or (b == edges[-1] and r["speed_mps"] == b)]
                counts.append(len(rr))
                rate.append(np.mean([fn(r) for r in rr]) if rr else np.nan)
            xs = (edges[:-1] + edges[1:]) / 2 + (j - 0.5) * width
            ax.bar(xs, rate, width=width, color=colors[name], alpha=0.8, label=name)
            for x_, r_, n_ in zip(xs, rate, counts):
                if n_:
                    ax.text(x_, (0 if np.isnan(r_) else r_) + 0.01, f"{r_:.2f}\n(n={n_})", ha="center", fontsize=7)
        ax.set_xticks((edges[:-1] + edges[1:]) / 2)
        ax.set_xticklabels([f"{a:.1f}–{b:.1f}" for a, b in zip(edges[:-1], edges[1:])])
        ax.set_xlabel("speed (m/s)")
        ax.set_title(label, fontsize=9)
        ax.set_ylim(0, 1.2)
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    paths.append(save(fig, out / "mc_success_rate.png", dpi))
    return paths
