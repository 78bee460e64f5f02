"""The plan of the Monte Carlo study: what each run draws, from which seed.

Run ``k`` of master seed ``S`` draws from
``numpy.random.Generator(PCG64([S, k]))``, in this order: the terrain seed
(integer in [0, 2³¹−1)), the speed U(:data:`MC_RANGES` ``speed_mps``), the
range-noise standard deviation U(``noise_std_m``), the per-beam per-ping
dropout probability U(``dropout_prob``) and the sounders' noise seed. So a
run's parameters depend only on (S, k): a larger ``--runs`` extends a plan
without changing its first runs. Kept apart from the runner so that the plan
can be read, extended and checked without dask or the FMUs.

With ``water=True`` (``--water``) each run also draws, after those, the
water and the sensors as they are (:data:`WATER_RANGES`): the beams' full
cone angle, the sounders' latency, the navigation drift fraction and its
seed, the current's speed and the direction it flows towards; the speed is
then the single-mission condition's :data:`WATER_SPEED_MPS` (a current up
to 1 m/s across a 1 m/s vehicle could not be crossed), the course is held
over the ground (``controller.course_hold = 1``) and both systems fly the
same draws.
"""
from __future__ import annotations

import math
from typing import Dict, List, Mapping

import numpy as np

from ..mission import scenarios
from .tables import StudyError

__all__ = ["MC_RANGES", "WATER_RANGES", "WATER_SPEED_MPS", "MC_ENGINES", "START", "GOAL", "START_ALTITUDE_M", "FAST_STOP_TIME",
           "FAST_START_ALTITUDE_M", "H_D_M", "SYSTEMS", "plan", "expected_length", "ground_speed_bound"]

#: Ranges of the per-run draws (uniform). Speeds: the paper's 1-3 m/s.
#: Noise: a single-beam echo sounder's range accuracy is of order 0.1 % of
#: the range to a few cm; 0-0.25 m at 10-20 m slant range is pessimistic.
#: Dropout: 0-10 % of pings per beam without a return (soft sediment,
#: aeration, steep incidence).
MC_RANGES = {"speed_mps": (1.0, 3.0), "noise_std_m": (0.0, 0.25), "dropout_prob": (0.0, 0.10)}
#: Ranges of the ``--water`` draws (uniform): single-beam echo sounders' full beam
#: angles 5-20 deg; processing latency 0-0.3 s; INS/DVL drift 0.1-1 % of the
#: distance travelled (Paull et al. 2014); coastal and shelf currents 0-1 m/s
#: towards any direction (deg clockwise from north).
WATER_RANGES = {"beam_width_deg": (5.0, 20.0), "latency_s": (0.0, 0.3), "nav_drift_fraction": (0.001, 0.01),
                "current_speed": (0.0, 1.0), "current_dir_deg": (0.0, 360.0)}
#: the speed of every ``--water`` run (m/s): the single-mission condition's
WATER_SPEED_MPS = 2.0
#: the Table 3 mission's geometry (:mod:`tfcosim.mission.scenarios`) over each random seabed
START = scenarios.SCENARIOS["table3"].start_xy_m
GOAL = scenarios.SCENARIOS["table3"].goal_xy_m
START_ALTITUDE_M = scenarios.START_ALTITUDE_M
#: --fast: start at h_d and simulate this long (s).
FAST_STOP_TIME = 60.0
FAST_START_ALTITUDE_M = 10.0
#: desired altitude of every run (m): the mission's h_d, not varied
H_D_M = scenarios.SCENARIOS["table3"].h_d_m
#: system name -> (run id prefix, extractor mode)
SYSTEMS = {"three-sounder": ("ts", 0), "altimeter": ("alt", 1)}
_INT31 = 2 ** 31 - 1
#: engines a Monte Carlo run can use: the FMUs under our master, or the in-process loop
MC_ENGINES = ("fmpy", "reference")


def plan(n_runs: int, seed: int = 0, fast: bool = False, baseline: bool = True,
         engine: str = "fmpy", water: bool = False) -> List[Dict[str, object]]:
    """The run specifications (JSON-serialisable dicts) of a Monte Carlo plan;
    ``engine`` (:data:`MC_ENGINES`) is part of each, so a folder's rows never
    mix engines; ``water``: the draws of :data:`WATER_RANGES` too."""
    if engine not in MC_ENGINES:
        raise StudyError(f"--engine {engine!r}: montecarlo runs {' or '.join(MC_ENGINES)}")
    if not isinstance(n_runs, int) or n_runs < 1:
        raise StudyError(f"--runs {n_runs!r}: must be a positive integer")
    if not isinstance(seed, int) or seed < 0:
        raise StudyError(f"--seed {seed!r}: must be a non-negative integer")
    specs = []
    for k in range(n_runs):
        rng = np.random.Generator(np.random.PCG64([seed, k]))
        terrain_seed = int(rng.integers(0, _INT31))
        speed = float(rng.uniform(*MC_RANGES["speed_mps"]))
        noise = float(rng.uniform(*MC_RANGES["noise_std_m"]))
        dropout = float(rng.uniform(*MC_RANGES["dropout_prob"]))
        sounder_seed = int(rng.integers(0, _INT31))
        wet = _water_draws(rng) if water else {}
        if water:
            speed = WATER_SPEED_MPS
        for system, (prefix, mode) in SYSTEMS.items():
            if mode == 1 and not baseline:
                continue
            specs.append({
                "run_id": f"{prefix}-{k:04d}", "index": k, "plan_seed": seed, "system": system, "mode": mode,
                "terrain": f"random7:{terrain_seed}", "speed_mps": speed, "noise_std_m": noise,
                "dropout_prob": dropout, "sounder_seed": sounder_seed,
                "start_altitude_m": FAST_START_ALTITUDE_M if fast else START_ALTITUDE_M,
                "stop_time_s": FAST_STOP_TIME if fast else None, "engine": engine, **wet,
            })
    return specs


def _water_draws(rng) -> Dict[str, object]:
    """The ``--water`` draws of one run, in the order of :data:`WATER_RANGES`, then the navigation seed."""
    out: Dict[str, object] = {k: float(rng.uniform(*r)) for k, r in WATER_RANGES.items()}
    out["nav_seed"] = int(rng.integers(0, _INT31))
    return out


def ground_speed_bound(spec: Mapping[str, object]) -> float:
    """The slowest speed over the ground the run can have (m/s): the speed
    through the water less a current straight against it."""
    return float(spec["speed_mps"]) - float(spec.get("current_speed", 0.0))


def expected_length(spec: Mapping[str, object]) -> float:
    """Simulated seconds a run is expected to take (longest first balances the workers)."""
    if spec.get("stop_time_s") is not None:
        return float(spec["stop_time_s"])
    return math.hypot(GOAL[0] - START[0], GOAL[1] - START[1]) / ground_speed_bound(spec)
