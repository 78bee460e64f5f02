"""The scenario battery: terrain-following cases the estimator was not tuned
on, each with its physical bound (:mod:`tfcosim.studies.bound`), run in-process.

A :class:`BatteryCase` is a seabed family with its geometry
(:mod:`components.seabed.families`), a speed, a desired altitude h_d, a
start heading (turning tracks) and sounder faults (noise, dropout, multipath
spikes, a stuck beam). Every case flies a straight track along +x from
(0, 0), starting level at h_d above the seabed, to the goal ``(length, 0)``;
the features begin 80 m in, after the vehicle has settled.

**Two sets.** :data:`CASES` holds a *tuning* set and a separate *validation*
set: the same families and conditions with different geometry (other flank
angles, wavelengths, step heights, canyon angles, hill layouts, altitudes and
speeds) and different seeds (tuning seeds 1000 + k, validation seeds
2000 + k, for the roughness and the sounders' noise). An estimator is tuned
on the tuning set only; the validation set says whether it generalises.

Runs use the reference loop (:mod:`tfcosim.engines.reference_loop`: the four components
in-process on the FMU master's schedule, the same numbers to 1e-9) with the
mission's parameters (the SSP's default bindings) and the case's seabed
object, so the whole battery takes minutes. :func:`run_case` returns the
case's row (the summary.json metrics, the bound, the targets' verdict);
:mod:`tfcosim.studies.battery_report` writes the table and the figure.
"""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Tuple

import numpy as np

from tfcosim_physics.seabed import GaussianFeature, GaussianSeabed
from tfcosim_physics.seabed import families as fam

__all__ = ["BatteryCase", "CASES", "SETS", "TARGETS", "cases", "seabed_of", "run_case", "target_checks",
           "target_failures", "error_limit",
           "LEAD_IN_M", "ERROR_MARGIN_M", "SATURATION_LIMIT"]

#: flat distance before the first feature (m): the vehicle settles there
LEAD_IN_M = 80.0
#: too-close limit L (m): how far below h_d a run may come; steps and rough seabeds 1.0 m
TOO_CLOSE_M = 0.75
TOO_CLOSE_STEP_M = 1.0
#: a loss of bottom lock longer than this in all is worth a warning (s); the first ping comes at 0.5 s
LOCK_LOSS_WARN_S = 2.0
#: target: max |err| after settling within the bound plus this (m)
ERROR_MARGIN_M = 0.5
#: target: stern plane saturated at most this fraction of the settled samples
SATURATION_LIMIT = 0.05
#: target on the altitude cases: max |err| ≤ ALT_SLOPE · h_d + ALT_OFFSET_M
ALT_SLOPE, ALT_OFFSET_M = 0.05, 0.3
SETS = ("tuning", "validation")


@dataclass(frozen=True)
class BatteryCase:
    """One case. ``geometry``: the family's parameters (m, degrees);
    ``faults``: SounderArray parameters (noise_std, dropout_prob,
    spike_prob, spike_range, stuck_beam); ``heading_deg``: start heading
    relative to the track (a turning track when non-zero)."""

    name: str
    set: str
    family: str
    geometry: Tuple[Tuple[str, float], ...] = ()
    speed: float = 2.0
    h_d: float = 10.0
    length: float = 400.0
    faults: Tuple[Tuple[str, float], ...] = ()
    heading_deg: float = 0.0
    seed: int = 0
    altitude_case: bool = False      #: the h_d-scaling target applies

    @property
    def geo(self) -> Dict[str, float]:
        return dict(self.geometry)

    @property
    def too_close(self) -> float:
        """The case's too-close limit L (m)."""
        return TOO_CLOSE_STEP_M if self.family in ("step", "rough") else TOO_CLOSE_M

    @property
    def random_faults(self) -> bool:
        """The sounders draw random numbers (noise, dropout, spikes): a seed matters."""
        f = dict(self.faults)
        return any(f.get(k, 0.0) > 0.0 for k in ("noise_std", "dropout_prob", "spike_prob"))

    @property
    def goal(self) -> Tuple[float, float]:
        return (self.length, 0.0)


def _hills(layout: str) -> List[tuple]:
    """The set's hill layout (xc, yc, height, σ) along the track; flanks 13.6-16.9°."""
    return {"tuning": [(150.0, 0.0, 12.0, 30.0), (290.0, 10.0, 18.0, 45.0), (400.0, -15.0, 10.0, 25.0)],
            "validation": [(140.0, 5.0, 15.0, 35.0), (280.0, -8.0, 20.0, 40.0), (410.0, 12.0, 8.0, 20.0)]}[layout]


def seabed_of(case: BatteryCase):
    """The case's seabed (a GridSeabed, or the analytic Gaussian seabed for hills without roughness)."""
    g, x0, n = case.geo, LEAD_IN_M, case.name
    span = case.length + 20.0
    if case.family == "flat":
        return fam.profile_seabed(lambda x: 0.0 * x, span, n)
    if case.family == "ridge":
        return fam.profile_seabed(lambda x: fam.ridge_elevation(x, x0, g["flank_deg"], g["height"], 0.5),
                                   span, n, dx=0.5)
    if case.family == "sinusoid":
        return fam.profile_seabed(lambda x: fam.sinusoid_elevation(x, x0, g["amplitude"], g["wavelength"],
                                                                   int(g["periods"])), span, n)
    if case.family == "step":
        dx = 0.5
        return fam.profile_seabed(lambda x: fam.step_elevation(x, x0 + 40.0, g["rise"], dx), span, n, dx=dx)
    if case.family == "canyon":
        return fam.canyon_seabed(x0 + 60.0, g["depth"], g["wall_deg"], g["floor"], g["cross_deg"], span, n)
    hills = _hills(case.set)
    if case.family == "rough":
        return fam.rough_hills_seabed(hills, g["rms"], g["corr"], case.seed, span, n)
    if case.family == "hills":
        feats = [GaussianFeature(f"H{k + 1}", x=xc, y=yc, height=h, sigma=s)
                 for k, (xc, yc, h, s) in enumerate(hills)]
        return GaussianSeabed(fam.BASE_DEPTH, feats, name=n)
    raise ValueError(f"battery case {case.name}: unknown family {case.family!r}")


def _catalogue() -> List[BatteryCase]:
    """Every case of both sets (the tuning set first)."""
    out: List[BatteryCase] = []

    def add(set_, name, family, geometry=None, **kw):
        k = sum(c.set == set_ for c in out)
        seed = (1000 if set_ == "tuning" else 2000) + k
        geo = tuple(sorted((geometry or {}).items()))
        out.append(BatteryCase(f"{set_[0]}-{name}", set_, family, geo, seed=seed, **kw))

    noise = (("noise_std", 0.5), ("dropout_prob", 0.5))
    spikes = (("spike_prob", 0.05), ("spike_range", 10.0))
    # --- tuning: the issue's own examples and their neighbours
    T = "tuning"
    add(T, "flat", "flat")
    for f in (5.0, 15.0, 25.0):
        add(T, f"ridge{f:g}", "ridge", {"flank_deg": f, "height": 10.0})
    add(T, "sin-a5-l60", "sinusoid", {"amplitude": 5.0, "wavelength": 60.0, "periods": 3})
    add(T, "sin-a2-l40", "sinusoid", {"amplitude": 2.0, "wavelength": 40.0, "periods": 4})
    add(T, "sin-a5-l40", "sinusoid", {"amplitude": 5.0, "wavelength": 40.0, "periods": 3})   # 38°
    for r in (3.0, -3.0):
        add(T, f"step{r:+g}", "step", {"rise": r})
    add(T, "canyon-d10-w30-x45", "canyon", {"depth": 10.0, "wall_deg": 30.0, "floor": 20.0, "cross_deg": 45.0})
    add(T, "canyon-d12-w60-x45", "canyon", {"depth": 12.0, "wall_deg": 60.0, "floor": 20.0, "cross_deg": 45.0})
    add(T, "rough-0.5", "rough", {"rms": 0.5, "corr": 5.0}, length=500.0)
    add(T, "hills", "hills", length=500.0)
    for h in (3.0, 20.0):
        add(T, f"hd{h:g}", "hills", h_d=h, length=500.0, altitude_case=True)
    for u in (0.5, 1.0, 3.0):
        add(T, f"u{u:g}", "hills", speed=u, length=500.0)
    add(T, "turn90", "hills", heading_deg=90.0, length=500.0)
    for u in (2.0, 3.0):
        add(T, f"noise-u{u:g}", "hills", speed=u, faults=noise, length=500.0)
    add(T, "spikes", "hills", faults=spikes, length=500.0)
    add(T, "stuck1", "hills", faults=(("stuck_beam", 1),), length=500.0)
    # --- validation: other geometry, other seeds
    V = "validation"
    add(V, "flat-u3", "flat", speed=3.0)
    for f in (10.0, 20.0, 30.0):
        add(V, f"ridge{f:g}", "ridge", {"flank_deg": f, "height": 15.0})
    add(V, "sin-a3-l30", "sinusoid", {"amplitude": 3.0, "wavelength": 30.0, "periods": 4})     # 32°
    add(V, "sin-a8-l150", "sinusoid", {"amplitude": 8.0, "wavelength": 150.0, "periods": 2})   # 18.5°
    add(V, "sin-a1-l20", "sinusoid", {"amplitude": 1.0, "wavelength": 20.0, "periods": 6})     # 17.4°
    for r in (1.0, 2.0, -4.0, 5.0, -5.0):
        add(V, f"step{r:+g}", "step", {"rise": r})
    add(V, "canyon-d8-w25-x30", "canyon", {"depth": 8.0, "wall_deg": 25.0, "floor": 15.0, "cross_deg": 30.0})
    add(V, "canyon-d15-w45-x60", "canyon", {"depth": 15.0, "wall_deg": 45.0, "floor": 30.0, "cross_deg": 60.0})
    add(V, "trench-d6-w20-x90", "canyon", {"depth": 6.0, "wall_deg": 20.0, "floor": 8.0, "cross_deg": 90.0})
    add(V, "rough-0.5", "rough", {"rms": 0.5, "corr": 5.0}, length=500.0)
    add(V, "rough-0.3", "rough", {"rms": 0.3, "corr": 3.0}, length=500.0)
    for h in (5.0, 15.0, 30.0):
        add(V, f"hd{h:g}", "hills", h_d=h, length=500.0, altitude_case=True)
    for u in (0.5, 1.5, 2.5, 4.0):
        add(V, f"u{u:g}", "hills", speed=u, length=500.0)
    add(V, "turn-120", "hills", heading_deg=-120.0, length=500.0)
    add(V, "turn60", "hills", heading_deg=60.0, length=500.0)
    for u in (2.0, 2.0, 3.0, 3.0):
        add(V, f"noise-u{u:g}-{sum(c.name.startswith(f'v-noise-u{u:g}') for c in out)}", "hills", speed=u,
            faults=noise, length=500.0)
    add(V, "spikes", "hills", faults=spikes, length=500.0)
    add(V, "spikes-step+3", "step", {"rise": 3.0}, faults=spikes)
    add(V, "stuck3", "hills", faults=(("stuck_beam", 3),), length=500.0)
    _shaped_faults(add, noise, spikes)
    out.sort(key=lambda c: SETS.index(c.set))      # stable: each set in the order added
    return out


def _shaped_faults(add, noise, spikes) -> None:
    """The sounders' faults and other speeds on the shaped seabeds (the faults of
    :func:`_catalogue` fly over the hills only), both sets: each case's seed counts
    within its own set, so adding them last keeps every other case's."""
    T, V = "tuning", "validation"
    add(T, "ridge12-h8-noise", "ridge", {"flank_deg": 12.0, "height": 8.0}, faults=noise)
    add(T, "step+2.5-noise", "step", {"rise": 2.5}, faults=noise)
    add(T, "step+4-u1", "step", {"rise": 4.0}, speed=1.0)
    add(T, "sin-a4-l80-noise", "sinusoid", {"amplitude": 4.0, "wavelength": 80.0, "periods": 3}, faults=noise)
    add(T, "canyon-d10-w35-x50-noise", "canyon", {"depth": 10.0, "wall_deg": 35.0, "floor": 25.0,
                                                  "cross_deg": 50.0}, faults=noise)
    add(T, "rough-0.7-spikes", "rough", {"rms": 0.7, "corr": 6.0}, faults=spikes, length=500.0)
    add(T, "hd25-noise", "hills", h_d=25.0, faults=noise, length=500.0, altitude_case=True)
    add(V, "ridge16-h12-noise", "ridge", {"flank_deg": 16.0, "height": 12.0}, faults=noise)
    add(V, "ridge14-h9-spikes", "ridge", {"flank_deg": 14.0, "height": 9.0}, faults=spikes)
    add(V, "step+3.5-noise", "step", {"rise": 3.5}, faults=noise)
    add(V, "step-3-u3", "step", {"rise": -3.0}, speed=3.0)
    add(V, "sin-a3-l90-noise", "sinusoid", {"amplitude": 3.0, "wavelength": 90.0, "periods": 2}, faults=noise)
    add(V, "canyon-d12-w30-x40-noise", "canyon", {"depth": 12.0, "wall_deg": 30.0, "floor": 20.0,
                                                  "cross_deg": 40.0}, faults=noise)
    add(V, "rough-0.4-spikes", "rough", {"rms": 0.4, "corr": 4.0}, faults=spikes, length=500.0)
    add(V, "hd20-noise", "hills", h_d=20.0, faults=noise, length=500.0, altitude_case=True)
    add(V, "ridge10-h15-u1", "ridge", {"flank_deg": 10.0, "height": 15.0}, speed=1.0)


#: every case of both sets
CASES: Tuple[BatteryCase, ...] = tuple(_catalogue())


def cases(set_name: str = "all", names: Optional[List[str]] = None, seeds: int = 1) -> List[BatteryCase]:
    """The cases of ``set_name`` (tuning, validation, all), optionally only
    ``names``. With ``seeds`` > 1 every case with random sounder faults
    (noise, dropout, spikes) is flown with that many seeds: the case itself
    and ``<name>/s<j>`` with seed ``1000 · seed + j`` (j = 1 … seeds − 1), so
    the two sets' seeds stay disjoint."""
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ValueError(f"--seeds {seeds!r}: must be a positive integer")
    if set_name not in SETS + ("all",):
        raise ValueError(f"--set-name {set_name!r}: choose tuning, validation or all")
    out = [c for c in CASES if set_name == "all" or c.set == set_name]
    if names:
        unknown = sorted(set(names) - {c.name for c in CASES})
        if unknown:
            raise ValueError(f"unknown battery case {unknown[0]!r}")
        other = sorted(set(names) - {c.name for c in out})
        if other:
            raise ValueError(f"battery case {other[0]!r} is not in the {set_name} set")
        out = [c for c in out if c.name in names]
    if seeds > 1:
        out = [r for c in out for r in ([c] + [replace(c, name=f"{c.name}/s{j}", seed=1000 * c.seed + j)
                                              for j in range(1, seeds)] if c.random_faults else [c])]
    return out


# ---------------------------------------------------------------------------
# one case
# ---------------------------------------------------------------------------
#: result columns a case records (the evaluation's inputs)
_COLUMNS = ("vehicle.x", "vehicle.y", "vehicle.z", "vehicle.theta", "controller.delta_s",
            "extractor.bottom_lock")
#: and those a case's figure adds (``--traces``)
_TRACE_COLUMNS = ("extractor.z_d", "extractor.z_seabed")
#: stop time = margin × track length / speed + slack (s); the run ends at the goal
_STOP_MARGIN, _STOP_SLACK_S = 1.15, 60.0


def case_parameters(case: BatteryCase, base: Mapping[str, Mapping[str, object]], seabed) -> Dict[str, dict]:
    """The mission's parameters (``base``, per component) with the case's
    start (level, at h_d above the seabed), speed, goal, h_d and sounder faults."""
    p = {c: dict(v) for c, v in base.items()}
    z0 = float(seabed.depth(0.0, 0.0)) - case.h_d
    p["vehicle"].update(x0=0.0, y0=0.0, z0=z0, theta0=0.0, psi0=math.radians(case.heading_deg), u0=case.speed)
    p["controller"].update(u_ref=case.speed, x_goal=case.goal[0], y_goal=case.goal[1])
    p["extractor"]["h_d"] = case.h_d
    p["sounders"].update({"terrain": "flat", "seed": case.seed, **dict(case.faults)})
    return p


def _fly(case: BatteryCase, params, seabed, schedule, extra: Tuple[str, ...] = ()):
    """Run the reference loop until the goal (or the stop time): (time, columns),
    the :data:`_COLUMNS` and ``extra``."""
    from tfcosim_physics.sounders import SounderArray
    from ..mission.evaluate import GOAL_TOLERANCE_M
    from ..engines.reference_loop import build_system, columns, reference_blocks
    sysm = build_system(params)
    sysm = sysm._replace(sounders=SounderArray(sysm.sounders.params, seabed), seabed=seabed)
    names = tuple(_COLUMNS) + tuple(extra)
    idx = [columns().index(c) for c in names]
    ix, iy = idx[0], idx[1]
    stop = _STOP_MARGIN * case.length / case.speed + _STOP_SLACK_S
    blocks = []
    for block in reference_blocks(sysm, schedule, schedule.ticks(round(stop / schedule.base_step)
                                                                 * schedule.base_step)):
        near = np.flatnonzero(np.hypot(block[:, ix] - case.goal[0], block[:, iy] - case.goal[1])
                              < GOAL_TOLERANCE_M)
        blocks.append(block[: (near[0] + 1) if near.size else len(block), idx].copy())
        if near.size:
            break
    out = np.concatenate(blocks)
    return schedule.time(np.arange(len(out))), {c: out[:, i] for i, c in enumerate(names)}


def _warnings(case: BatteryCase, b, s_prof, metrics) -> List[str]:
    w = []
    if b.exceeds_slope:
        w.append(f"the seabed slopes at {b.max_slope_deg:.0f}° (s={s_prof:.0f} m along the track) where the "
                 f"vehicle can fly {b.gamma_max_deg:.0f}°")
    if not b.followable:
        w.append(f"not followable: no path within the limits keeps within h_d/2 (bound {b.error_m:.1f} m)")
    if metrics.get("settle_time_s") is None:
        w.append("never settled into the ±0.25 m band")
    lost_s = (metrics.get("lost_bottom_lock_fraction") or 0.0) * (metrics.get("sim_time_s") or 0.0)
    if lost_s > LOCK_LOSS_WARN_S:
        w.append(f"bottom lock lost for {lost_s:.0f} s in all")
    if not metrics.get("reached_goal"):
        w.append("goal not reached")
    return w


#: the targets, in the order a verdict names them
TARGETS = ("completed", "contact", "too_close", "error", "saturation")


def error_limit(row: Mapping[str, object]) -> float:
    """The max |err| target (m): bound + 0.5 m; on the altitude cases
    0.05 h_d + 0.3 m above the bound instead (0 on their gentle hills)."""
    if row.get("altitude_case"):
        return float(row["bound_m"]) + ALT_SLOPE * float(row["h_d_m"]) + ALT_OFFSET_M
    return float(row["bound_m"]) + ERROR_MARGIN_M


def target_checks(row: Mapping[str, object]) -> Dict[str, Optional[str]]:
    """Each target (:data:`TARGETS`) of a followable case's row: ``None`` when
    met, else what was measured. ``completed``: the run ended ok at the goal
    and settled; ``contact``: no seabed contact; ``too_close``: at most L
    below h_d; ``error``: max |err| after settling within :func:`error_limit`;
    ``saturation``: stern plane saturated at most 5 % after settling."""
    out: Dict[str, Optional[str]] = dict.fromkeys(TARGETS)
    err = row.get("max_abs_altitude_error_m")
    if row.get("status") != "ok" or not row.get("reached_goal") or err is None:
        out["completed"] = (f"run {row.get('status')}: {row.get('reason', '')}" if row.get("status") != "ok"
                            else "goal not reached" if not row.get("reached_goal") else "never settled")
        if row.get("status") != "ok" or err is None:
            return out
    if row.get("collided"):
        out["contact"] = f"seabed contact (min clearance {row.get('min_clearance_m', float('nan')):.2f} m)"
    below = row.get("max_error_below_m") or 0.0
    if below > row["too_close_limit_m"] + 1e-9:
        out["too_close"] = f"{below:.2f} m too close > {row['too_close_limit_m']:g} m"
    if err > error_limit(row) + 1e-9:
        out["error"] = f"max err {err:.2f} m > {error_limit(row):.2f} m (bound {row['bound_m']:.2f} m)"
    sat = row.get("stern_plane_saturation_fraction_settled") or 0.0
    if sat > SATURATION_LIMIT:
        out["saturation"] = f"stern plane saturated {100 * sat:.1f} % > {100 * SATURATION_LIMIT:.0f} %"
    return out


def target_failures(row: Mapping[str, object]) -> List[str]:
    """What :func:`target_checks` finds missed, in :data:`TARGETS` order."""
    return [m for m in target_checks(row).values() if m]


def run_case(case: BatteryCase, base: Mapping[str, Mapping[str, object]], schedule,
             traces: Optional[Path] = None) -> Dict[str, object]:
    """Fly one case and compute its bound; never raises (a failure is a row).
    ``traces``: a folder for the case's figure (:mod:`tfcosim.studies.battery_traces`)."""
    from tfcosim_physics.vehicle import VehicleParams
    from tfcosim_physics.vehicle.limits import vertical_limits
    from .bound import error_bound, track_profile
    from ..mission.evaluate import altitude_true, summarize_columns
    t0 = _time.perf_counter()
    row: Dict[str, object] = {"case": case.name, "set": case.set, "family": case.family,
                              "speed_mps": case.speed, "h_d_m": case.h_d, "too_close_limit_m": case.too_close,
                              "altitude_case": case.altitude_case, "seed": case.seed,
                              "geometry": " ".join(f"{k}={v:g}" for k, v in case.geometry),
                              "faults": " ".join(f"{k}={v:g}" for k, v in case.faults),
                              "heading_deg": case.heading_deg}
    try:
        seabed = seabed_of(case)
        params = case_parameters(case, base, seabed)
        time, data = _fly(case, params, seabed, schedule, _TRACE_COLUMNS if traces is not None else ())
        vp = VehicleParams(**{k: v for k, v in params["vehicle"].items()
                              if k in VehicleParams.__dataclass_fields__})
        alt = altitude_true(seabed, data["vehicle.x"], data["vehicle.y"], data["vehicle.z"])
        metrics = summarize_columns(time, {**data, "altitude_true": alt}, case.h_d, case.goal, vp.delta_s_max)
        lim = vertical_limits(vp, case.speed, float(params["controller"]["theta_max"]))
        k = np.arange(0, len(time), max(1, int(round(1.0 / (case.speed * schedule.base_step)))))
        s, depth = track_profile(seabed, np.column_stack([data["vehicle.x"][k], data["vehicle.y"][k]]))
        b = error_bound(depth, s[1] - s[0], case.h_d, lim.gamma_max, lim.kappa_max, case.too_close)
        s_steep = float(s[int(np.argmax(np.abs(np.diff(depth))))])
        row.update(metrics)
        row.update({"status": "ok", "reason": "", "bound_m": b.error_m, "bound_below_m": b.below_m,
                    "followable": b.followable, "exceeds_slope": b.exceeds_slope,
                    "seabed_max_slope_deg": b.max_slope_deg, "gamma_max_deg": b.gamma_max_deg,
                    "turn_radius_m": b.turn_radius_m,
                    "gap_m": (metrics["max_abs_altitude_error_m"] - b.error_m)
                    if metrics.get("max_abs_altitude_error_m") is not None else None,
                    "warnings": "; ".join(_warnings(case, b, s_steep, metrics))})
    except Exception as e:  # noqa: BLE001 - a failed case is a result
        msg = str(e).strip().splitlines()[0] if str(e).strip() else ""
        row.update({"status": "failed", "reason": f"{type(e).__name__}: {msg}"[:300], "followable": None})
    fails = target_failures(row) if row.get("followable") is not False else []
    row["verdict"] = ("not followable" if row.get("followable") is False
                      else "pass" if not fails else "fail: " + "; ".join(fails))
    if traces is not None and row["status"] == "ok":
        from .battery_traces import plot_case, trace_path
        try:
            plot_case(trace_path(traces, case.name), case, data, alt, row, vp.delta_s_max)
        except Exception as e:  # noqa: BLE001 - the flight's row stands without its figure
            row["warnings"] = "; ".join(filter(None, [str(row.get("warnings") or ""),
                                                      f"trace figure not written: {type(e).__name__}: {e}"]))
    row["wall_time_s"] = round(_time.perf_counter() - t0, 2)
    return row
