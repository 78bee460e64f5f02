"""What one run is asked to do (:class:`RunConfig`), what it returns
(:class:`RunResult`), the errors for bad input, and the parsing and checking
of the run options (``--set``, ``--start``/``--goal``, rates, speed, angles,
terrain, stop time) into parameter and step overrides."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from . import scenarios
from ..cosim.errors import RunOutcome
from ..cosim.schedule import BASE_STEP, ScheduleError, step_for_rate
from ..util.errors import BadInput

__all__ = ["RunError", "SetupError", "RunConfig", "RunResult", "parse_set", "parse_xy", "rate_to_step",
           "overrides", "stop_time", "is_file_spec", "BASE_STEP"]


class RunError(BadInput):
    """Bad run configuration (one line, names the option and the value)."""


class SetupError(RunError):
    """An FMU rejected the system before the first step (instantiation,
    parameters, initialisation): bad input, nothing was simulated. The message
    is the master's one line with the FMU's own log message, e.g.
    ``vehicle: fmi2ExitInitializationMode returned fatal at t=0 s: parameter
    m=0.0 is invalid: must be > 0``."""


def parse_set(items: Sequence[str]) -> Dict[Tuple[str, str], str]:
    """``["controller.c1=0.3", ...]`` -> ``{("controller", "c1"): "0.3"}``."""
    out = {}
    for it in items or ():
        if "=" not in it or "." not in it.split("=", 1)[0]:
            raise RunError(f"--set {it!r}: expected Component.variable=value")
        key, value = it.split("=", 1)
        comp, var = key.split(".", 1)
        if not comp or not var:
            raise RunError(f"--set {it!r}: expected Component.variable=value")
        out[(comp.strip(), var.strip())] = value.strip()
    return out


@dataclass
class RunConfig:
    """What one mission run is asked to do (the options of ``tfcosim run``);
    None means the scenario's / the SSP's value."""
    ssp: Optional[Path] = None
    scenario: str = "table3"
    parameter_sets: List[str] = field(default_factory=list)
    speed: Optional[float] = None
    alpha1: Optional[float] = None
    alpha3: Optional[float] = None
    control_rate: Optional[float] = None
    sonar_rate: Optional[float] = None
    coupling: str = "gauss-seidel"
    engine: str = "fmpy"
    stop_time: Optional[float] = None
    sets: Dict[Tuple[str, str], object] = field(default_factory=dict)
    #: True (default): the first seabed contact ends the run (status "collided");
    #: False: keep flying and count contacts (the status is "collided" all the same)
    stop_on_contact: bool = True
    progress: bool = True
    plots: bool = True
    #: write report.html (the interactive report, :mod:`tfcosim.plots.report`)
    report: bool = True
    #: a grid file or a terrain name (sets ``sounders.terrain``); None: the SSP's
    terrain: Optional[str] = None
    #: interpolate the grid file's NODATA holes up to this width (m; ``#fill=M`` on the terrain string)
    fill_nodata: Optional[object] = None
    #: start / goal (x north, y east) in metres, "X,Y" or a pair; None: the
    #: scenario's, or the grid's diagonal from 10 % to 90 % for a grid file
    #: (for a grid with NODATA: 10 % to 90 % of the longest straight line inside the data)
    start: Optional[object] = None
    goal: Optional[object] = None
    #: start heading (deg clockwise from north, i.e. towards east at 90); None: towards the goal
    heading: Optional[float] = None
    #: start altitude above the seabed at the start (m); None: the mission's (40 m, or half the depth)
    start_altitude: Optional[float] = None
    #: replace the results of an earlier run in ``out_dir`` (else a non-empty folder is refused)
    overwrite: bool = False
    #: result columns kept in memory for the caller (None: all); results.csv always has all
    keep_columns: Optional[Sequence[str]] = None
    #: desired altitude h_d (m): the extractor's and the evaluation's; None: the SSP's (10 m)
    altitude: Optional[object] = None
    #: clearance floor (m): a run whose true clearance fell below it, without a
    #: contact, is "unsafe"; None: h_d / 2
    min_clearance: Optional[object] = None
    #: called with each warning found before the flight (one line), e.g. to print it
    on_warning: Optional[object] = None
    #: a gridded current field (NetCDF ``u``, ``v``; sets ``vehicle.current_file``); None: the SSP's
    current: Optional[str] = None
    #: called with the simulated time (s) after every checked chunk of rows (every engine:
    #: every 5 s of simulated time): progress displays, and tests that act at a simulated time
    on_progress: Optional[object] = None


@dataclass
class RunResult:
    """Where the run's files are, its summary (summary.json) and the outcome
    (``time``/``data``: the kept columns of every row)."""
    out_dir: Path
    summary: Dict
    outcome: RunOutcome

    @property
    def ok(self) -> bool:
        return self.outcome.status == "ok"


def rate_to_step(rate, option):
    """The step (s) of a rate option (Hz) on the base step, None for None;
    :class:`RunError` naming the option and the value otherwise."""
    try:
        return step_for_rate(rate, option)
    except ScheduleError as e:
        raise RunError(str(e)) from None


def overrides(cfg: RunConfig) -> Dict[Tuple[str, str], object]:
    """The parameter overrides ``(component, variable) -> value`` the options
    give (speed, beam angles, terrain, heading, ``--set``; ``--set`` wins)."""
    ov: Dict[Tuple[str, str], object] = {}
    if cfg.speed is not None:
        if not (math.isfinite(cfg.speed) and cfg.speed > 0):
            raise RunError(f"--speed {cfg.speed!r}: must be > 0 m/s")
        ov[("vehicle", "u0")] = cfg.speed
        ov[("controller", "u_ref")] = cfg.speed
    for name, val in (("alpha1_deg", cfg.alpha1), ("alpha3_deg", cfg.alpha3)):
        if val is not None:
            if not (0.0 < val < 180.0):
                raise RunError(f"--{name.split('_')[0]} {val!r}: must lie in (0, 180) degrees")
            ov[("sounders", name)] = val
            ov[("extractor", name)] = val
    if cfg.altitude is not None:
        from .preflight import number
        h = number(cfg.altitude, f"--altitude {cfg.altitude}")
        given = cfg.sets.get(("extractor", "h_d"))
        if given is not None and _as_float(given) != h:
            raise RunError(f"--altitude {cfg.altitude} and --set extractor.h_d={given}: choose one")
        ov[("extractor", "h_d")] = h
    if cfg.terrain is not None:
        t = str(cfg.terrain).strip()
        if not t:
            raise RunError("--terrain '': give a built-in name, random<n>:<seed> or a .asc/.nc/.bag file")
        base = t.rsplit("#", 1)[0]
        if is_file_spec(t) and Path(base).expanduser().is_file():
            t = str(Path(base).expanduser().resolve()) + t[len(base):]   # the FMU may run elsewhere
        ov[("sounders", "terrain")] = t
    if cfg.current is not None:
        c = Path(str(cfg.current).strip()).expanduser()
        if not str(cfg.current).strip() or not c.is_file():
            raise RunError(f"--current {cfg.current!r}: file not found (a NetCDF file with u and v)")
        ov[("vehicle", "current_file")] = str(c.resolve())       # the FMU may run elsewhere
    if cfg.fill_nodata is not None:
        ov[("sounders", "terrain")] = _with_fill(cfg, ov.get(("sounders", "terrain")))
    if cfg.heading is not None:
        if not (isinstance(cfg.heading, (int, float)) and math.isfinite(cfg.heading)):
            raise RunError(f"--heading {cfg.heading!r}: must be a finite angle in degrees (0 north, 90 east)")
        ov[("vehicle", "psi0")] = math.radians(cfg.heading)
    ov.update(cfg.sets)
    return ov


def _with_fill(cfg: RunConfig, terrain: Optional[str]) -> str:
    """The terrain string with ``fill=M`` added to its ``#`` suffix (``--fill-nodata M``)."""
    from .preflight import number
    m = number(cfg.fill_nodata, f"--fill-nodata {cfg.fill_nodata}")
    if not m > 0:
        raise RunError(f"--fill-nodata {cfg.fill_nodata}: must be a width in metres > 0")
    if terrain is None or not is_file_spec(terrain):
        raise RunError(f"--fill-nodata {cfg.fill_nodata}: applies to a grid file (--terrain FILE), "
                       f"not to {terrain or 'the scenario terrain'!r}")
    if "#" in terrain:
        base, frag = terrain.rsplit("#", 1)
        if "fill=" in frag.lower():
            raise RunError(f"--fill-nodata {cfg.fill_nodata} and --terrain {cfg.terrain}: both give fill=; choose one")
        return f"{base}#{frag},fill={m:g}"
    return f"{terrain}#fill={m:g}"


def _as_float(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return None


def stop_time(cfg: RunConfig, params: Mapping[Tuple[str, str], object], desc_stop: Optional[float]) -> float:
    """``--stop-time`` rounded to the base step, else the scenario rule
    (:func:`tfcosim.mission.scenarios.default_stop_time`), else the SSP's."""
    if cfg.stop_time is not None:
        st = cfg.stop_time
        if not (isinstance(st, (int, float)) and math.isfinite(st) and st > 0):
            raise RunError(f"--stop-time {st!r}: must be a positive number of seconds")
        if st < BASE_STEP:
            raise RunError(f"--stop-time {st!r}: shorter than one base step ({BASE_STEP:g} s)")
        return round(st / BASE_STEP) * BASE_STEP
    st = scenarios.default_stop_time(params, BASE_STEP)
    if st is not None:
        return st
    if desc_stop:
        return desc_stop
    raise RunError("no stop time: give --stop-time")


def parse_xy(text, option: str) -> Tuple[float, float]:
    """``"-400,-400"`` -> ``(-400.0, -400.0)`` (metres, x north, y east)."""
    if isinstance(text, (tuple, list)) and len(text) == 2:
        parts = [str(v) for v in text]
    else:
        parts = str(text).replace(" ", "").split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x, y = float(parts[0]), float(parts[1])
    except ValueError:
        raise RunError(f"{option} {text!r}: expected X,Y in metres (x north, y east), "
                       f"e.g. {option} -400,-400") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise RunError(f"{option} {text!r}: X and Y must be finite numbers of metres")
    return x, y


def is_file_spec(terrain: str) -> bool:
    """True when ``terrain`` names a grid file, not a built-in or random terrain."""
    from tfcosim_physics.seabed import BUILTIN_SEABEDS, parse_random_spec
    key = terrain.strip()
    if key.lower() in BUILTIN_SEABEDS:
        return False
    try:
        return parse_random_spec(key) is None
    except ValueError:
        return True
