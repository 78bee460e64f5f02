"""A mission over a survey grid with holes (NODATA): where it flies by default,
the check of a given track, and what the run records about the holes.

The geometry is :mod:`components.seabed.nodata`; this module words it for the
command line (one-line errors, the warning about filled holes) and for
``summary.json`` (its ``nodata`` key).
"""
from __future__ import annotations

from typing import Optional, Tuple

from .runconfig import RunError

__all__ = ["has_holes", "default_track", "check_track", "nodata_summary", "fill_warning"]

#: the default start and goal lie this far along the longest line inside the data, from each end
TRACK_MARGIN = 0.1


def has_holes(seabed) -> bool:
    """True for a gridded seabed with NODATA cells."""
    return getattr(seabed, "valid_cells", None) is not None


def default_track(seabed) -> Tuple[Tuple[float, float], Tuple[float, float]]:
    """Start and goal at 10 % and 90 % of the longest straight line inside the data
    (:func:`components.seabed.nodata.longest_valid_line`)."""
    from tfcosim_physics.seabed import longest_valid_line
    p, q = longest_valid_line(seabed)
    a, b = TRACK_MARGIN, 1.0 - TRACK_MARGIN
    return ((p[0] + a * (q[0] - p[0]), p[1] + a * (q[1] - p[1])),
            (p[0] + b * (q[0] - p[0]), p[1] + b * (q[1] - p[1])))


def check_track(seabed, start, goal, given: Tuple[bool, bool]) -> None:
    """:class:`RunError` when the straight track from ``start`` to ``goal``
    enters a cell without data, naming the first one. ``given``: whether
    ``--start`` and ``--goal`` were given (for the message)."""
    from tfcosim_physics.seabed import first_nodata_on_segment
    hit = first_nodata_on_segment(seabed, start, goal)
    if hit is None:
        return
    what = " to ".join(f"{opt} {p[0]:g},{p[1]:g}" if g else f"the default {opt[2:]} {p[0]:.1f},{p[1]:.1f}"
                       for opt, p, g in (("--start", start, given[0]), ("--goal", goal, given[1])))
    where = ("starts over NODATA" if hit.distance_m <= 0.0 else
             f"enters NODATA {hit.distance_m:.1f} m from the start, at x={hit.x:.1f}, y={hit.y:.1f} m")
    from tfcosim_physics.seabed import longest_valid_line
    p, q = longest_valid_line(seabed)
    raise RunError(f"{what}: the track {where} (first cell without data centred at x={hit.cell_x:.1f}, "
                   f"y={hit.cell_y:.1f} m of the grid {seabed.name!r}); the longest straight line inside the "
                   f"data runs from {p[0]:.1f},{p[1]:.1f} to {q[0]:.1f},{q[1]:.1f} (or fill small holes "
                   "with --fill-nodata M)")


def nodata_summary(seabed) -> Optional[dict]:
    """``summary.json`` ``nodata``: the NODATA nodes left and what was filled;
    None for a grid without holes and nothing filled."""
    fill = getattr(seabed, "nodata_fill", None)
    if not has_holes(seabed) and (fill is None or not fill.filled_nodes):
        return None
    out = {"nodes": int(getattr(seabed, "nodata_nodes", 0)),
           "cells_without_data": int(seabed.valid_cells.size - seabed.valid_cells.sum()) if has_holes(seabed) else 0,
           "cells": int(seabed.valid_cells.size) if has_holes(seabed) else int((seabed.nx - 1) * (seabed.ny - 1))}
    if fill is not None:
        out["fill_nodata_m"] = fill.max_across_m
        out["filled_nodes"] = fill.filled_nodes
        out["filled_holes"] = [{"nodes": h.nodes, "across_m": round(h.across_m, 3), "x_m": round(h.x, 2),
                                "y_m": round(h.y, 2)} for h in fill.holes]
        out["holes_left"] = fill.remaining_holes
    return out


def fill_warning(seabed) -> Optional[str]:
    """One line on what ``--fill-nodata`` filled (a warning: those depths are made up)."""
    fill = getattr(seabed, "nodata_fill", None)
    if fill is None:
        return None
    if not fill.holes:
        return (f"--fill-nodata {fill.max_across_m:g}: no hole of at most {fill.max_across_m:g} m across; "
                f"{fill.remaining_nodes} NODATA node(s) left as they are")
    big = fill.holes[0]
    widest = max(h.across_m for h in fill.holes)
    return (f"--fill-nodata {fill.max_across_m:g}: interpolated {fill.filled_nodes} grid node(s) in "
            f"{len(fill.holes)} hole(s) (harmonic interpolation; widest {widest:.1f} m across; largest "
            f"{big.nodes} node(s) at x={big.x:.1f}, y={big.y:.1f} m); {fill.remaining_nodes} NODATA node(s) "
            f"left in {fill.remaining_holes} wider or open region(s) (summary.json 'nodata')")
