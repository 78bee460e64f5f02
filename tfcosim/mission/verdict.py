"""The verdict on a flown mission, from its result columns and metrics
(:func:`tfcosim.mission.evaluate.summarize`): did the clearance floor hold, did it
ever settle into the altitude band, and the warnings an operator needs
(bottom lock lost for long, the stern plane at its limit, the floor broken).

Statuses (the exit status of ``tfcosim run``): ``ok`` (0) the floor held
and the vehicle settled; ``unsafe`` (4) the true clearance fell below the
floor (``--min-clearance``, default h_d / 2) without a contact; ``failed``
(3) never settled into the band; ``collided`` (3) stays what
:mod:`tfcosim.mission.run` decides. Metrics, not physics: the physical limits are in
:mod:`components.vehicle.limits` and :mod:`components.seabed.track`.
"""
from __future__ import annotations

from typing import Dict, List, Mapping, Optional, Tuple

import numpy as np

from .evaluate import SETTLE_BAND_M

__all__ = ["LOCK_LOSS_WARN_S", "SATURATION_WARN_FRACTION", "floor_breach", "longest_stretch",
           "flown_warnings", "judge"]

#: A loss of bottom lock at least this long is worth a warning (s): ten pings
#: at 2 Hz, 10 m of track flown without the seabed at 2 m/s.
LOCK_LOSS_WARN_S = 5.0
#: Stern plane at its limit for more than this fraction of the samples after
#: settling: the vehicle is at the edge of its control authority.
SATURATION_WARN_FRACTION = 0.05


def floor_breach(time, alt, x, y, floor: float) -> Optional[Dict[str, float]]:
    """Where the true clearance ``alt`` first fell below ``floor`` and where it
    was lowest (``t_first``, ``x_first``, ``y_first``, ``t_min``, ``x_min``,
    ``y_min``, ``clearance_min``); None when it never did. NaN rows (outside a
    grid) are ignored."""
    a = np.where(np.isfinite(alt), np.asarray(alt, float), np.inf)
    below = a < floor
    if not below.any():
        return None
    i, k = int(np.argmax(below)), int(np.argmin(a))
    return {"t_first": float(time[i]), "x_first": float(x[i]), "y_first": float(y[i]),
            "t_min": float(time[k]), "x_min": float(x[k]), "y_min": float(y[k]), "clearance_min": float(a[k])}


def longest_stretch(time, flag) -> Tuple[float, float]:
    """The longest run of consecutive true samples of ``flag``: (duration,
    start time) in s; (0, nan) when none. A run lasts from its first sample
    to the first sample after it (to the last sample at the end)."""
    f = np.asarray(flag, bool)
    t = np.asarray(time, float)
    if not f.any():
        return 0.0, float("nan")
    edges = np.diff(np.concatenate(([0], f.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    t_end = np.where(ends < len(t), t[np.minimum(ends, len(t) - 1)], t[-1])
    dur = t_end - t[starts]
    j = int(np.argmax(dur))
    return float(dur[j]), float(t[starts[j]])


def flown_warnings(time, data: Mapping[str, np.ndarray], summary: Mapping, h_d: float,
                   floor: float, complete: bool = True) -> List[str]:
    """One-line warnings about the flown mission: the floor broken, bottom
    lock lost for at least :data:`LOCK_LOSS_WARN_S`, never settled, the
    stern plane at its limit for more than :data:`SATURATION_WARN_FRACTION`
    after settling."""
    out: List[str] = []
    br = floor_breach(time, data.get("altitude_true", ()), data.get("vehicle.x", ()), data.get("vehicle.y", ()),
                      floor) if len(time) else None
    if br is not None and not summary.get("collided"):
        out.append(f"true clearance {br['clearance_min']:.2f} m at t={br['t_min']:.1f} s "
                   f"(x={br['x_min']:.1f} m, y={br['y_min']:.1f} m), below the {floor:.2f} m floor "
                   f"({br['clearance_min'] / h_d:.0%} of h_d = {h_d:g} m)")
    lock = data.get("extractor.bottom_lock")
    if lock is not None and len(lock):
        dur, t0 = longest_stretch(time, np.asarray(lock, float) < 0.5)
        if dur >= LOCK_LOSS_WARN_S:
            frac = summary.get("lost_bottom_lock_fraction")
            out.append(f"bottom lock lost for {dur:.1f} s from t={t0:.1f} s"
                       + (f" ({frac:.0%} of the mission without lock)" if frac is not None else ""))
    if summary.get("settle_time_s") is None and len(time):
        out.append(f"never settled into the ±{SETTLE_BAND_M:g} m band around h_d = {h_d:g} m"
                   + ("" if complete else f" in the {summary.get('sim_time_s', 0.0):g} s asked for (--stop-time)")
                   + _lock_note(summary))
    sat = summary.get("stern_plane_saturation_fraction_settled")     # the descent saturates it by design
    if sat is not None and sat > SATURATION_WARN_FRACTION:
        out.append(f"stern plane at its limit {sat:.0%} of the time after settling: the vehicle is at the edge "
                   f"of its control authority")
    return out


def _lock_note(summary: Mapping) -> str:
    frac = summary.get("lost_bottom_lock_fraction")
    return f": no bottom lock for {frac:.0%} of the mission" if frac else ""


def judge(status: str, reason: str, time, data: Mapping[str, np.ndarray], summary: Mapping, h_d: float,
          floor: float, complete: bool = True) -> Tuple[str, str]:
    """The run's status and reason after the evaluation. Only a run that
    ended normally (``ok``, or ``stopped`` by the monitor) is judged: never
    settled -> ``failed`` (only a ``complete`` mission: one that reached its
    goal or flew its whole default stop time; a run cut short by the user's
    stop time is warned about instead); the floor broken -> ``unsafe`` (both:
    ``failed``, the reason says both). Others (collided, failed,
    interrupted) keep theirs."""
    if status not in ("ok", "stopped") or not len(time):
        return status, reason
    notes: List[str] = []
    new = status
    if summary.get("settle_time_s") is None and complete:
        new = "failed"
        notes.append(f"never settled into the ±{SETTLE_BAND_M:g} m band around h_d = {h_d:g} m"
                     + _lock_note(summary))
    br = floor_breach(time, data.get("altitude_true", ()), data.get("vehicle.x", ()), data.get("vehicle.y", ()),
                      floor)
    if br is not None:
        new = "unsafe" if new != "failed" else new
        notes.append(f"true clearance below the {floor:.2f} m floor (--min-clearance) from t={br['t_first']:.1f} s "
                     f"(x={br['x_first']:.1f} m, y={br['y_first']:.1f} m); lowest {br['clearance_min']:.2f} m "
                     f"at t={br['t_min']:.1f} s (x={br['x_min']:.1f} m, y={br['y_min']:.1f} m)")
    if not notes:
        return status, reason
    return new, "; ".join(notes + ([reason] if reason else []))
