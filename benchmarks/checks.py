"""The benchmark's own plausibility checks: every timed run must end where
the reference loop's vehicle ends (within tolerances scaled by the distance
travelled), so no row can time a no-op or a broken trajectory."""
from __future__ import annotations

import math
from typing import Dict, Tuple

from tfcosim.cosim.schedule import BASE_STEP

__all__ = ["plausibility", "verify", "BASE"]

BASE = BASE_STEP


def plausibility(ref_final: Dict[str, float], ref_x0: float, ref_y0: float):
    """Tolerances scaled by the distance the reference vehicle travelled,
    loose enough for other couplings and rates (jacobi, all at 50 Hz) and
    for engines that start every input at 0 (a depth transient of a few
    metres), far too tight for a run that did not move the vehicle (the
    horizontal check is the one that catches a no-op)."""
    travel = math.hypot(ref_final["vehicle.x"] - ref_x0, ref_final["vehicle.y"] - ref_y0)
    return {"travel_m": travel, "xy_m": 0.5 + 0.03 * travel, "z_m": 3.0 + 0.01 * travel}


def verify(trial, ref_final, tol, stop) -> Tuple[bool, str, Dict[str, float]]:
    delta = {k: trial.final[k] - ref_final[k] for k in ref_final}
    bad = []
    if not all(math.isfinite(v) for v in trial.final.values()):
        bad.append("non-finite final state")
    for k in ("vehicle.x", "vehicle.y"):
        if not abs(delta[k]) <= tol["xy_m"]:
            bad.append(f"final {k} {trial.final[k]:.3f} m is {delta[k]:+.3f} m from the reference (tolerance {tol['xy_m']:.2f} m)")
    if not abs(delta["vehicle.z"]) <= tol["z_m"]:
        bad.append(f"final vehicle.z {trial.final['vehicle.z']:.3f} m is {delta['vehicle.z']:+.3f} m from the reference "
                   f"(tolerance {tol['z_m']:.2f} m)")
    if not abs(trial.t_end - stop) <= 1.5 * BASE:
        bad.append(f"reached t = {trial.t_end:g} s, not {stop:g} s")
    return (not bad), "; ".join(bad), delta
