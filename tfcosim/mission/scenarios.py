"""The missions, in one table: per scenario the parameter sets it applies,
its seabed, start, goal, desired altitude h_d, the start altitude used for
a start given on the command line, and the stop-time rules.

Everything that runs a mission (``tfcosim run``, the studies, the Monte
Carlo, the engine comparison, the benchmarks) reads its mission knowledge
from here instead of keeping a copy. The SSP is what the FMUs are given:
a scenario's start, goal, h_d and seabed are those of its parameter sets
(``ssp/parameters/*.ssv``); the values below are the same numbers, stated
for the code that needs them without reading an SSP (defaults, plots,
benchmarks), and ``tests/tfcosim/test_scenarios.py`` checks that the two
agree.

Frame and units as everywhere in the project: x north, y east, z down (m).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, Mapping, Optional, Tuple

from ..util.errors import BadInput

__all__ = ["Scenario", "SCENARIOS", "NAMES", "get", "START_ALTITUDE_M", "STOP_TIME_MARGIN",
           "default_stop_time", "goal_of", "h_d_of", "start_depth"]

#: altitude (m) of a start given by --start/--terrain (Table 3 starts at 40 m;
#: in water shallower than 80 m the vehicle starts at half the depth)
START_ALTITUDE_M = 40.0
#: Default stop time = margin x straight-line distance / speed: the track over
#: the seabed is longer than the straight line (pitching: horizontal speed is
#: u cos(theta)); the run ends earlier when the goal is reached.
STOP_TIME_MARGIN = 1.10


@dataclass(frozen=True)
class Scenario:
    """One mission. ``parameter_sets``: the SSV sets applied on top of the
    SSP's component-level bindings (empty: the bindings alone, the Table 3
    mission). ``full_stop_s``: the fixed stop time of a run that must do the
    whole mission's work whatever happens at the goal (engine comparisons,
    benchmarks); a normal run uses :func:`default_stop_time` and ends at the
    goal."""
    name: str
    description: str
    parameter_sets: Tuple[str, ...]
    seabed: str
    start_xy_m: Tuple[float, float]
    goal_xy_m: Tuple[float, float]
    h_d_m: float
    speed_mps: float
    full_stop_s: float

    @property
    def distance_m(self) -> float:
        """Straight-line distance from the start to the goal (m)."""
        return math.hypot(self.goal_xy_m[0] - self.start_xy_m[0], self.goal_xy_m[1] - self.start_xy_m[1])


_TABLE3 = dict(seabed="table3", start_xy_m=(-400.0, -400.0), goal_xy_m=(400.0, 400.0), h_d_m=10.0,
               speed_mps=2.0, full_stop_s=566.0)
_PROFILE2D = dict(seabed="profile2d", start_xy_m=(0.0, 0.0), goal_xy_m=(1200.0, 0.0), h_d_m=10.0,
                  speed_mps=2.0, full_stop_s=600.0)

#: name -> scenario, in the order the command line lists them
SCENARIOS: Dict[str, Scenario] = {s.name: s for s in (
    Scenario("table3", "the paper's 3-D Table 3 mission (section 4.3): 7 Gaussian hills, "
             "(-400, -400) -> (400, 400) m", (), **_TABLE3),
    Scenario("profile2d", "the paper's vertical profile (sections 4.1-4.2): 1200 m north over "
             "slopes, a step and a trench", ("profile2d",), **_PROFILE2D),
    Scenario("baseline", "Table 3 with a single downward altimeter instead of three sounders",
             ("baseline_altimeter",), **_TABLE3),
    Scenario("baseline-profile2d", "profile2d with a single downward altimeter",
             ("profile2d", "baseline_altimeter"), **_PROFILE2D),
)}
NAMES: Tuple[str, ...] = tuple(SCENARIOS)


def get(name: str) -> Scenario:
    """The scenario ``name``; ValueError naming the choices otherwise."""
    try:
        return SCENARIOS[name]
    except (KeyError, TypeError):
        raise BadInput(f"--scenario {name!r}: choose one of {', '.join(NAMES)}") from None


def _xy(params: Mapping[Tuple[str, str], object], comp: str, kx: str, ky: str,
        default: Tuple[float, float]) -> Tuple[float, float]:
    return (float(params.get((comp, kx), default[0])), float(params.get((comp, ky), default[1])))


def goal_of(params: Mapping[Tuple[str, str], object], scenario: Optional[Scenario] = None) -> Tuple[float, float]:
    """The goal (x, y) of a run's effective parameters (the controller's
    ``x_goal``/``y_goal``); the scenario's where a value is missing."""
    return _xy(params, "controller", "x_goal", "y_goal", (scenario or SCENARIOS["table3"]).goal_xy_m)


def h_d_of(params: Mapping[Tuple[str, str], object], scenario: Optional[Scenario] = None) -> float:
    """The desired altitude h_d (m) of a run's effective parameters (the extractor's)."""
    return float(params.get(("extractor", "h_d"), (scenario or SCENARIOS["table3"]).h_d_m))


def default_stop_time(params: Mapping[Tuple[str, str], object], base_step: float) -> Optional[float]:
    """``STOP_TIME_MARGIN`` x start-to-goal distance / ``controller.u_ref``,
    rounded up to a whole base step; None when the parameters do not give
    a start, a goal and a speed."""
    try:
        dist = math.hypot(float(params[("controller", "x_goal")]) - float(params[("vehicle", "x0")]),
                          float(params[("controller", "y_goal")]) - float(params[("vehicle", "y0")]))
        u = float(params[("controller", "u_ref")])
        return math.ceil(STOP_TIME_MARGIN * dist / u / base_step) * base_step
    except (KeyError, ValueError, ZeroDivisionError):
        return None


def start_depth(seabed_depth_m: float) -> float:
    """Initial vehicle depth z0 (m) over a seabed ``seabed_depth_m`` deep for a
    start given on the command line: :data:`START_ALTITUDE_M` above it, or
    half the depth in water shallower than twice that."""
    return max(seabed_depth_m - START_ALTITUDE_M, 0.5 * seabed_depth_m)
