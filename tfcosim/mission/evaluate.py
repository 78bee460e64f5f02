"""Run evaluation: the true altitude on the base grid and the one set of
metrics of a run (:func:`summarize`), under the key names of
``summary.json``. The run summary, the studies' tables and the Monte Carlo
rows all come from :func:`summarize`; the key definitions are documented
in the README (``summary.json`` keys) and docs/results.md. Uses the same
seabed model as the SounderArray (``components``)."""
from __future__ import annotations

import math
from typing import Dict, Mapping, Optional, Tuple

import numpy as np

from tfcosim_physics.vehicle import HULL_RADIUS_M, VehicleParams

__all__ = ["HULL_RADIUS_M", "GOAL_TOLERANCE_M", "SETTLE_BAND_M", "DEFAULT_DELTA_S_MAX", "altitude_true",
           "summarize", "summarize_columns", "onsets", "saturation_fraction", "WINDOW_KEYS"]

#: Distance to the goal (m) at which the mission counts as completed.
GOAL_TOLERANCE_M = 10.0
#: Errors are evaluated after settling: from the first base step with
#: |altitude error| < 0.25 m (a wider band, 1 m in the first round, would make
#: a maximum error below about that band impossible to show).
SETTLE_BAND_M = 0.25
#: The vehicle's default stern-plane limit (rad).
DEFAULT_DELTA_S_MAX = VehicleParams.delta_s_max
#: Metrics of a window (``<name>_<key>``) of :func:`summarize`.
WINDOW_KEYS = ("max_abs_altitude_error_m", "max_error_below_m", "min_clearance_m",
               "stern_plane_saturation_fraction")


def altitude_true(seabed, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """True vertical altitude above the seabed (m) at every sample."""
    return seabed.depth_array(np.asarray(x, float), np.asarray(y, float)) - np.asarray(z, float)


def onsets(flag) -> int:
    """Number of times ``flag`` becomes true (a true first sample counts):
    contact events, lost-bottom-lock events."""
    f = np.asarray(flag, bool)
    if not f.size:
        return 0
    return int(np.count_nonzero(f[1:] & ~f[:-1]) + int(f[0]))


def saturation_fraction(delta, limit: float) -> float:
    """Fraction of samples with ``|delta|`` at its limit (rad, rad)."""
    d = np.asarray(delta, float)
    return float(np.mean(np.abs(d) >= limit * (1 - 1e-9))) if d.size else float("nan")


def _settled(time: np.ndarray, err: np.ndarray) -> Tuple[int, Dict[str, float]]:
    """The index of the first sample inside the settle band (``len(err)``
    if none) and the error metrics from there on."""
    inside = np.flatnonzero(np.abs(err) < SETTLE_BAND_M)
    if not inside.size:
        return len(err), dict.fromkeys(("max_abs_altitude_error_m", "rms_altitude_error_m", "max_error_above_m",
                                        "max_error_below_m", "settle_time_s"), float("nan"))
    k = int(inside[0])
    e = err[k:]
    return k, {"max_abs_altitude_error_m": float(np.max(np.abs(e))),
               "rms_altitude_error_m": float(np.sqrt(np.mean(e * e))),
               "max_error_above_m": float(np.max(e)), "max_error_below_m": float(-np.min(e)),
               "settle_time_s": float(time[k])}


def summarize(time: np.ndarray, alt_true: np.ndarray, h_d: float, x: np.ndarray,
              y: np.ndarray, goal: tuple, extra: Mapping | None = None, *,
              delta_s=None, delta_s_max: float = DEFAULT_DELTA_S_MAX, theta=None, bottom_lock=None,
              windows: Optional[Mapping[str, Tuple[float, float]]] = None) -> Dict:
    """The metrics of one run (the ``summary.json`` keys; NaN -> ``None``).

    Parameters
    ----------
    time : (N,) s; alt_true : (N,) m, NaN where the vehicle is outside a
    gridded terrain (those rows are left out and counted); h_d : desired
    altitude (m); x, y : (N,) m, vehicle track; goal : (x_goal, y_goal) m.
    delta_s (rad), theta (rad), bottom_lock (0/1): optional (N,) columns for
    the stern-plane, pitch and bottom-lock metrics; delta_s_max : the stern
    plane's limit (rad). windows : name -> (x_min, x_max): metrics over the
    settled samples with the vehicle's x inside, keys ``<name>_<key>`` for
    :data:`WINDOW_KEYS`.

    "After settling" means from the first sample with ``|alt_true - h_d|``
    below :data:`SETTLE_BAND_M`.
    """
    time = np.asarray(time, float)
    alt_all = np.asarray(alt_true, float)
    ok = np.isfinite(alt_all)
    has_rows = bool(ok.any())
    t, alt = time[ok], alt_all[ok]
    xs, ys = np.asarray(x, float)[ok], np.asarray(y, float)[ok]
    err = alt - h_d
    k, settled = _settled(t, err)
    out: Dict[str, object] = dict(settled)
    dist = np.hypot(xs - goal[0], ys - goal[1])
    contact = np.where(ok, alt_all, np.inf) < HULL_RADIUS_M
    out.update({
        "min_clearance_m": float(np.min(alt)) if has_rows else float("nan"),
        "collided": bool(contact.any()),
        "contact_events": onsets(contact),
        "first_contact_time_s": float(time[np.argmax(contact)]) if contact.any() else None,
        "reached_goal": bool(dist.size and np.min(dist) < GOAL_TOLERANCE_M),
        "final_goal_distance_m": float(dist[-1]) if dist.size else float("nan"),
        "sim_time_s": float(t[-1] - t[0]) if len(t) else 0.0,
        "settle_band_m": SETTLE_BAND_M,
    })
    if not ok.all() and len(ok):
        out["rows_outside_terrain"] = int(np.count_nonzero(~ok))
    if bottom_lock is not None:
        lost = np.asarray(bottom_lock, float) < 0.5
        out["lost_bottom_lock_events"] = onsets(lost)
        out["lost_bottom_lock_fraction"] = float(np.mean(lost)) if lost.size else float("nan")
    if delta_s is not None:
        ds_all = np.asarray(delta_s, float)
        out["stern_plane_saturation_fraction"] = saturation_fraction(ds_all, delta_s_max)
        d = ds_all[ok][k:]
        if d.size > 1:
            dur = float(t[-1] - t[k])
            sgn = np.sign(d)
            out["stern_plane_saturation_fraction_settled"] = saturation_fraction(d, delta_s_max)
            out["stern_plane_sign_flips_per_s"] = int(np.count_nonzero(sgn[1:] * sgn[:-1] < 0)) / dur
            out["stern_plane_mean_rate_deg_s"] = float(np.degrees(np.sum(np.abs(np.diff(d)))) / dur)
            out["stern_plane_rms_deg"] = float(np.degrees(np.sqrt(np.mean(d * d))))
        else:
            out.update(dict.fromkeys(("stern_plane_saturation_fraction_settled", "stern_plane_sign_flips_per_s",
                                      "stern_plane_mean_rate_deg_s", "stern_plane_rms_deg")))
    if theta is not None:
        th = np.asarray(theta, float)[ok][k:]
        out["pitch_rms_deg"] = float(np.degrees(np.sqrt(np.mean(th * th)))) if th.size else None
        out["pitch_max_abs_deg"] = float(np.degrees(np.max(np.abs(th)))) if th.size else None
    for name, (a, b) in (windows or {}).items():
        m = (np.arange(len(t)) >= k) & (xs >= a) & (xs <= b)
        ew, aw = err[m], alt[m]
        out[f"{name}_max_abs_altitude_error_m"] = float(np.max(np.abs(ew))) if ew.size else None
        out[f"{name}_max_error_below_m"] = float(-np.min(ew)) if ew.size else None
        out[f"{name}_min_clearance_m"] = float(np.min(aw)) if aw.size else None
        out[f"{name}_stern_plane_saturation_fraction"] = (
            saturation_fraction(np.asarray(delta_s, float)[ok][m], delta_s_max)
            if delta_s is not None and ew.size else None)
    if extra:
        out.update(extra)
    return {key: (None if isinstance(v, float) and not math.isfinite(v) else v) for key, v in out.items()}


def summarize_columns(time: np.ndarray, data: Mapping[str, np.ndarray], h_d: float, goal: tuple,
                      delta_s_max: float = DEFAULT_DELTA_S_MAX,
                      windows: Optional[Mapping[str, Tuple[float, float]]] = None) -> Dict:
    """:func:`summarize` of a run's result columns (names as in
    ``results.csv``: ``altitude_true``, ``vehicle.x`` ...; the optional
    ``controller.delta_s``, ``vehicle.theta``, ``extractor.bottom_lock``
    are used when present; a run without rows has none of them)."""
    none = np.zeros(0)
    return summarize(time, data.get("altitude_true", none), h_d, data.get("vehicle.x", none),
                     data.get("vehicle.y", none), goal,
                     delta_s=data.get("controller.delta_s"), delta_s_max=delta_s_max,
                     theta=data.get("vehicle.theta"), bottom_lock=data.get("extractor.bottom_lock"),
                     windows=windows)
