"""Paper studies and sweeps: ``tfcosim study <name>``.

Every study is one command that runs a set of missions through
:func:`tfcosim.mission.run.run_mission` (engine ``fmpy`` by default: the four FMUs
under our master), writes each run's ``results.csv`` / ``summary.json`` into
``OUT/<case>/``, and writes the study's table (``metrics.csv``,
``metrics.md``), its figures (``*.png``) and ``study.json`` (command,
settings, per-case metrics) into ``OUT`` (default
``runs/study-<name>-<stamp>``).

========== ===================================================================
study      what
========== ===================================================================
speeds     profile2d at u = 1, 2, 3 m/s (paper Figs 4-6)
angles     profile2d, alpha1/alpha3 in {30, 60} x {120, 150} deg (Figs 7-10)
table3     the 3-D Table 3 mission (Figs 11-13) at 2 m/s, plus 1 and 3 m/s
baseline   three sounders vs a single downward altimeter (extractor mode 1,
           parameter set ``baseline_altimeter``) on profile2d (steep parts)
           and Table 3 at 1-3 m/s
rates      controller at 2, 5, 10, 25, 50 Hz (sonar 2 Hz) on Table 3 and
           profile2d with the paper's, the mission's and 2 Hz gains
montecarlo random seabeds (``random7:<seed>``), speeds, sensor noise and
           dropout on dask.distributed (:mod:`tfcosim.studies.montecarlo`)
battery    the scenario battery: seabed families, altitudes, speeds, turns and
           sensor faults, each case against its physical bound, in a tuning
           and a validation set (:mod:`tfcosim.studies.battery`)
========== ===================================================================

``--fast`` shortens every run (and trims the sweeps) for tests.

A case's row in the table holds its labels and the run's metrics from
:func:`tfcosim.mission.evaluate.summarize` under the ``summary.json`` names
(``max_abs_altitude_error_m``, ``stern_plane_saturation_fraction_settled``,
..., defined in the README and docs/results.md), over the 50 Hz rows of
its ``results.csv``; the profile2d cases add the steep parts
(:data:`PROFILE2D_WINDOWS`, keys ``<part>_<key>``). The figures are drawn
by :mod:`tfcosim.studies.figures`; the table I/O and the study context are in
:mod:`tfcosim.studies.tables`.
"""
from __future__ import annotations

import sys
import time as _time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..mission.evaluate import DEFAULT_DELTA_S_MAX, WINDOW_KEYS, summarize_columns
from .figures import plot_rates, plot_rates_delta_s, plot_table3, plot_track_panels
from ..util.files import atomic_write, new_run_dir, write_json
from .tables import StudyContext, StudyError, command_line, fmt, markdown_table, read_table, write_table

__all__ = ["STUDIES", "StudyError", "StudyContext", "Case", "CaseResult", "run_case", "run_cases",
           "write_table", "read_table", "add_arguments", "main", "run_study",
           "PAPER_GAINS", "GAINS_2HZ", "PROFILE2D_WINDOWS", "CONTROL_RATES"]

STUDIES = ("speeds", "angles", "table3", "baseline", "rates", "montecarlo", "battery")

#: The paper's controller gains (§4).
PAPER_GAINS = {("controller", "c1"): 1.5, ("controller", "c2"): 5.0,
               ("controller", "c3"): 2.5, ("controller", "p2"): 3.0}
#: Gains for a 2 Hz controller: the mission's c1 with slower pitch loops
#: (c2, c3) and a larger Lyapunov weight p2 (the theta_e gain is
#: 1/(c1^2 p2)), so that the gains times the 0.5 s hold stay near 1.
GAINS_2HZ = {("controller", "c2"): 2.0, ("controller", "c3"): 1.0, ("controller", "p2"): 10.0}
#: Controller rates of the rate study (Hz); the sonar stays at 2 Hz.
CONTROL_RATES = (2, 5, 10, 25, 50)
#: Steep parts of profile2d (vehicle x, m): each feature and the ~60 m
#: behind it where the response to it happens (components.seabed segments).
PROFILE2D_WINDOWS = {"ridge": (500.0, 700.0), "canyon": (700.0, 860.0), "step": (930.0, 1010.0)}
#: Simulated time of a run in ``--fast`` mode (s); enough to settle from
#: 40 m altitude at 1 m/s.
FAST_STOP_TIME = 120.0


# ---------------------------------------------------------------------------
# cases and their runs
# ---------------------------------------------------------------------------
@dataclass
class Case:
    """One mission of a study: a folder name, the columns that describe it
    in the table, and what :class:`tfcosim.mission.run.RunConfig` needs."""

    name: str
    labels: Dict[str, object]
    scenario: str = "table3"
    parameter_sets: List[str] = field(default_factory=list)
    speed: Optional[float] = None
    control_rate: Optional[float] = None
    sets: Dict[Tuple[str, str], object] = field(default_factory=dict)
    stop_time: Optional[float] = None
    windows: Optional[Dict[str, Tuple[float, float]]] = None


def _delta_s_max(sets: Mapping[Tuple[str, str], object]) -> float:
    for key in (("controller", "delta_s_max"), ("vehicle", "delta_s_max")):
        if key in sets:
            return float(sets[key])
    return DEFAULT_DELTA_S_MAX


@dataclass
class CaseResult:
    case: Case
    row: Dict[str, object]
    time: np.ndarray
    data: Dict[str, np.ndarray]
    summary: Dict[str, object]


def run_case(case: Case, ctx: StudyContext) -> CaseResult:
    """Run one case into ``ctx.out/<case.name>/`` and compute its metrics."""
    from ..mission.run import RunConfig, run_mission
    cfg = RunConfig(ssp=ctx.ssp, scenario=case.scenario,
                    parameter_sets=list(ctx.parameter_sets) + list(case.parameter_sets),
                    speed=case.speed, control_rate=case.control_rate, engine=ctx.engine,
                    stop_time=case.stop_time, sets=dict(case.sets), progress=False, plots=False,
                    stop_on_contact=False, overwrite=True)   # count contacts; status "collided" = not ok
    res = run_mission(cfg, ctx.out / case.name)
    s = res.summary
    data = dict(res.outcome.data)
    data["time"] = res.outcome.time
    row: Dict[str, object] = {"case": case.name, **case.labels}
    if res.outcome.data:
        row.update(summarize_columns(res.outcome.time, data, float(s["h_d_m"]), tuple(s["goal_xy_m"]),
                                     _delta_s_max(case.sets), case.windows))
    row.update({"status": s["status"], "reason": s.get("reason", ""),
                "reached_goal": s.get("reached_goal"), "sim_time_s": s.get("sim_time_s"),
                "wall_time_s": round(float(s.get("wall_time_s") or 0.0), 3)})
    # keep only what the study figures use (a sweep holds every case in memory)
    data = {k: v for k, v in data.items() if k in PLOT_COLUMNS}
    return CaseResult(case, row, res.outcome.time, data, s)


#: result columns the study figures read
PLOT_COLUMNS = ("time", "altitude_true", "vehicle.x", "vehicle.y", "vehicle.z", "vehicle.theta",
                "extractor.z_d", "controller.delta_s", "controller.theta_d")


def run_cases(cases: Sequence[Case], ctx: StudyContext) -> List[CaseResult]:
    out = []
    for i, c in enumerate(cases, 1):
        r = run_case(c, ctx)
        row = r.row
        ctx.say(f"[{i}/{len(cases)}] {c.name}: {row['status']}, "
                f"max|err| {fmt(row.get('max_abs_altitude_error_m'))} m, "
                f"min clearance {fmt(row.get('min_clearance_m'))} m, "
                f"δs sat {fmt(row.get('stern_plane_saturation_fraction_settled'))}, {row['wall_time_s']:.1f} s")
        out.append(r)
    return out


#: the metric columns (key, header) of a study's Markdown table
_METRIC_COLS = [("max_abs_altitude_error_m", "max (m)"), ("max_error_above_m", "above (m)"),
                ("max_error_below_m", "below (m)"), ("rms_altitude_error_m", "RMS (m)"),
                ("min_clearance_m", "clr (m)"), ("collided", "contact"),
                ("stern_plane_saturation_fraction_settled", "δs sat"),
                ("stern_plane_sign_flips_per_s", "flips/s"),
                ("stern_plane_mean_rate_deg_s", "mean abs dδs/dt (°/s)"), ("reached_goal", "goal")]


def _finish(ctx: StudyContext, name: str, results: Sequence[CaseResult], label_cols: Sequence[Tuple[str, str]],
            extra_md: str = "", metric_cols=None, figures: Sequence[Path] = ()) -> List[Dict[str, object]]:
    rows = [r.row for r in results]
    write_table(ctx.out / "metrics.csv", rows)
    md = f"# Study `{name}`\n\nCommand: `{command_line(ctx)}`\n\n"
    md += markdown_table(rows, list(label_cols) + list(metric_cols or _METRIC_COLS)) + extra_md
    if figures:
        md += "\nFigures: " + ", ".join(f"`{Path(p).name}`" for p in figures) + "\n"
    atomic_write(ctx.out / "metrics.md", lambda f: f.write(md))
    write_json(ctx.out / "study.json", {
        "study": name, "command": command_line(ctx), "fast": ctx.fast, "engine": ctx.engine,
        "ssp": str(ctx.ssp) if ctx.ssp else None, "created": datetime.now().isoformat(timespec="seconds"),
        "figures": [Path(p).name for p in figures], "rows": rows})
    from ..plots.index import write_study_index
    write_study_index(ctx.out, name, rows, list(label_cols) + list(metric_cols or _METRIC_COLS), figures,
                      command_line(ctx))
    if not ctx.quiet:
        print(md)
        print(f"study {name}: table {ctx.out / 'metrics.csv'}, page {ctx.out / 'index.html'}")
    return rows


# ---------------------------------------------------------------------------
# the studies
# ---------------------------------------------------------------------------
def study_speeds(ctx: StudyContext) -> List[Dict[str, object]]:
    cases = [Case(f"u{u:g}", {"terrain": "profile2d", "speed_mps": float(u)}, scenario="profile2d",
                  parameter_sets=[f"speed{u}"], stop_time=FAST_STOP_TIME if ctx.fast else None,
                  windows=PROFILE2D_WINDOWS)
             for u in (1, 2, 3)]
    res = run_cases(cases, ctx)
    figs = [plot_track_panels(ctx.out / f"speeds_u{int(r.case.labels['speed_mps'])}.png", [r],
                              f"profile2d, u = {r.case.labels['speed_mps']:g} m/s (cf. paper Fig "
                              f"{3 + int(r.case.labels['speed_mps'])})")
            for r in res]
    figs.append(plot_track_panels(ctx.out / "speeds_compare.png", res, "profile2d at 1, 2, 3 m/s"))
    return _finish(ctx, "speeds", res, [("speed_mps", "u (m/s)")], figures=figs,
                   extra_md=_windows_md(res))


def _windows_md(res: Sequence[CaseResult]) -> str:
    rows = []
    for r in res:
        for w in PROFILE2D_WINDOWS:
            if r.row.get(f"{w}_max_abs_altitude_error_m") is not None:
                rows.append({"case": r.case.name, "part": w, **{k: r.row.get(f"{w}_{k}") for k in WINDOW_KEYS}})
    if not rows:
        return ""
    return ("\nSteep parts of profile2d (vehicle x windows "
            + ", ".join(f"{k} {a:g}–{b:g} m" for k, (a, b) in PROFILE2D_WINDOWS.items()) + "):\n\n"
            + markdown_table(rows, [("case", "case"), ("part", "part"), ("max_abs_altitude_error_m", "max (m)"),
                                    ("max_error_below_m", "below (m)"), ("min_clearance_m", "clr (m)"),
                                    ("stern_plane_saturation_fraction", "δs sat")]))


def study_angles(ctx: StudyContext) -> List[Dict[str, object]]:
    cases = [Case(f"a{a1}_{a3}", {"terrain": "profile2d", "alpha1_deg": a1, "alpha3_deg": a3, "speed_mps": 2.0},
                  scenario="profile2d", parameter_sets=[f"angles_{a1}_{a3}"],
                  stop_time=FAST_STOP_TIME if ctx.fast else None, windows=PROFILE2D_WINDOWS)
             for a1 in (30, 60) for a3 in (120, 150)]
    res = run_cases(cases, ctx)
    figs = [plot_track_panels(ctx.out / f"angles_{r.case.name}.png", [r],
                              f"profile2d, u = 2 m/s, α1 = {r.case.labels['alpha1_deg']}°, "
                              f"α3 = {r.case.labels['alpha3_deg']}° (cf. paper Fig {7 + i})")
            for i, r in enumerate(res)]
    figs.append(plot_track_panels(ctx.out / "angles_compare.png", res, "installation angles, profile2d, 2 m/s"))
    cols = list(_METRIC_COLS) + [("stern_plane_rms_deg", "δs RMS (°)")]
    return _finish(ctx, "angles", res, [("alpha1_deg", "α1 (°)"), ("alpha3_deg", "α3 (°)")],
                   metric_cols=cols, figures=figs, extra_md=_windows_md(res))


def study_table3(ctx: StudyContext) -> List[Dict[str, object]]:
    cases = [Case(f"u{u:g}", {"terrain": "table3", "speed_mps": float(u)}, scenario="table3",
                  parameter_sets=[f"speed{u}"], stop_time=FAST_STOP_TIME if ctx.fast else None)
             for u in (2, 1, 3)]
    res = run_cases(cases, ctx)
    from tfcosim_physics.seabed import load_seabed
    figs = plot_table3(ctx.out, res[0], load_seabed(str(res[0].summary.get("terrain", "table3"))))
    figs.append(plot_track_panels(ctx.out / "table3_along_track.png", res,
                                  "Table 3 mission along track at 1, 2, 3 m/s", xkey="s"))
    return _finish(ctx, "table3", res, [("speed_mps", "u (m/s)")], figures=figs)


def study_baseline(ctx: StudyContext) -> List[Dict[str, object]]:
    speeds = (2,) if ctx.fast else (1, 2, 3)
    cases = []
    systems = (("three-sounder", []), ("altimeter", ["baseline_altimeter"]))
    for u in speeds:
        for sysname, extra in systems:
            sets: Dict[Tuple[str, str], object] = {}
            stop = None
            if ctx.fast:
                # start just before the ridge at h_d so the steep parts are reached quickly
                sets = {("vehicle", "x0"): 480.0, ("vehicle", "z0"): 90.0}
                stop = round(530.0 / u, 2)
            cases.append(Case(f"profile2d_u{u}_{sysname}", {"terrain": "profile2d", "speed_mps": float(u),
                                                            "system": sysname},
                              scenario="profile2d", parameter_sets=[f"speed{u}", *extra], sets=sets,
                              stop_time=stop, windows=PROFILE2D_WINDOWS))
    for u in speeds:
        for sysname, extra in systems:
            cases.append(Case(f"table3_u{u}_{sysname}", {"terrain": "table3", "speed_mps": float(u),
                                                         "system": sysname},
                              scenario="table3", parameter_sets=[f"speed{u}", *extra],
                              stop_time=FAST_STOP_TIME if ctx.fast else None))
    res = run_cases(cases, ctx)
    figs = []
    for terrain in ("profile2d", "table3"):
        for u in speeds:
            pair = [r for r in res if r.case.labels["terrain"] == terrain and r.case.labels["speed_mps"] == u]
            figs.append(plot_track_panels(ctx.out / f"baseline_{terrain}_u{u}.png", pair,
                                          f"{terrain}, u = {u} m/s: three sounders vs single altimeter",
                                          xkey="x" if terrain == "profile2d" else "s"))
    cols = [("max_abs_altitude_error_m", "max (m)"), ("max_error_below_m", "below (m)"),
            ("rms_altitude_error_m", "RMS (m)"), ("min_clearance_m", "clr (m)"), ("collided", "contact"),
            ("contact_events", "contacts"), ("lost_bottom_lock_events", "lock losses"),
            ("stern_plane_saturation_fraction_settled", "δs sat"), ("reached_goal", "goal")]
    return _finish(ctx, "baseline", res, [("terrain", "terrain"), ("speed_mps", "u (m/s)"), ("system", "system")],
                   metric_cols=cols, figures=figs, extra_md=_windows_md(res))


def study_rates(ctx: StudyContext) -> List[Dict[str, object]]:
    rates = (2, 50) if ctx.fast else CONTROL_RATES
    gains = (("paper", PAPER_GAINS), ("mission", {}), ("2hz", GAINS_2HZ))
    cases = []
    for terrain in ("table3", "profile2d"):
        for gname, g in gains:
            for rate in rates:
                cases.append(Case(f"{terrain}_{gname}_{rate}hz",
                                  {"terrain": terrain, "gains": gname, "control_hz": float(rate), "speed_mps": 2.0},
                                  scenario=terrain, control_rate=float(rate), sets=dict(g),
                                  stop_time=FAST_STOP_TIME if ctx.fast else None,
                                  windows=PROFILE2D_WINDOWS if terrain == "profile2d" else None))
    res = run_cases(cases, ctx)
    for r in res:   # flips per controller tick: how close to a 2-cycle (bang-bang) limit cycle
        f = r.row.get("stern_plane_sign_flips_per_s")
        r.row["stern_plane_sign_flips_per_tick"] = None if f is None else f / r.case.labels["control_hz"]
    figs = [plot_rates(ctx.out / f"rates_{terrain}.png", res, terrain) for terrain in ("table3", "profile2d")]
    figs.append(plot_rates_delta_s(ctx.out / "rates_2hz_delta_s.png", res))
    cols = [("max_abs_altitude_error_m", "max (m)"), ("max_error_below_m", "below (m)"),
            ("rms_altitude_error_m", "RMS (m)"), ("min_clearance_m", "clr (m)"), ("collided", "contact"),
            ("stern_plane_saturation_fraction_settled", "δs sat"), ("stern_plane_sign_flips_per_s", "flips/s"),
            ("stern_plane_sign_flips_per_tick", "flips/tick"),
            ("pitch_rms_deg", "θ RMS (°)"), ("reached_goal", "goal")]
    gain_md = ("\nGains: paper = c1 1.5, c2 5, c3 2.5, p2 3; mission = the SSP defaults "
               "(c1 0.2, c2 3.5, c3 1, p2 20, tau_zd 1 s); 2hz = mission with c2 2, c3 1, p2 10. "
               "Sonar and extractor at 2 Hz in every case.\n")
    return _finish(ctx, "rates", res, [("terrain", "terrain"), ("gains", "gains"), ("control_hz", "ctl (Hz)")],
                   metric_cols=cols, figures=figs, extra_md=gain_md)


def study_montecarlo(ctx: StudyContext):
    from .montecarlo import run_montecarlo_study
    return run_montecarlo_study(ctx)


def study_battery(ctx: StudyContext):
    from .battery_report import run_battery_study
    return run_battery_study(ctx)


_RUNNERS: Dict[str, Callable[[StudyContext], object]] = {
    "speeds": study_speeds, "angles": study_angles, "table3": study_table3,
    "baseline": study_baseline, "rates": study_rates, "montecarlo": study_montecarlo,
    "battery": study_battery,
}


def run_study(name: str, ctx: StudyContext):
    if name not in _RUNNERS:
        raise StudyError(f"study {name!r}: choose one of {', '.join(STUDIES)}")
    from ..mission.run import ENGINES
    if ctx.engine not in ENGINES:
        raise StudyError(f"--engine {ctx.engine!r}: choose one of {', '.join(ENGINES)}")
    if name not in ("montecarlo", "battery"):     # these validate their plan first
        ctx.out.mkdir(parents=True, exist_ok=True)
    return _RUNNERS[name](ctx)


# ---------------------------------------------------------------------------
# command line
# ---------------------------------------------------------------------------
def add_arguments(parser) -> None:
    parser.add_argument("name", choices=STUDIES, help="which study")
    parser.add_argument("--out", help="output folder (default: runs/study-<name>-<stamp>)")
    parser.add_argument("--fast", action="store_true", help="short runs / few runs (tests, smoke checks)")
    parser.add_argument("--engine", default="fmpy", help="fmpy (default: the FMUs), reference, libcosim, ecos")
    parser.add_argument("--ssp", help="SSP file (default: build/terrain_following.ssp, built if missing)")
    parser.add_argument("--quiet", action="store_true", help="no per-run lines, tables or progress bar")
    parser.add_argument("--parameter-set", action="append", default=[], metavar="NAME",
                        help="parameter set applied to every case before its own, e.g. 'paper' (the paper's "
                             "method and gains) or 'slope_preview' (the first round's mission); repeatable; "
                             "not for montecarlo")
    mc = parser.add_argument_group("montecarlo")
    mc.add_argument("--runs", type=int, help="number of random missions (default 200; --fast: 4)")
    mc.add_argument("--seed", type=int, default=0, help="master seed of the plan (default 0)")
    mc.add_argument("--scheduler", help="address of an existing dask scheduler (default: a LocalCluster)")
    mc.add_argument("--workers", type=int, default=2,
                    help="LocalCluster worker processes (montecarlo), worker processes (battery); default 2")
    mc.add_argument("--retry-failed", action="store_true", help="rerun runs recorded as failed")
    mc.add_argument("--no-baseline", action="store_true",
                    help="skip the single-altimeter baseline on the same seeds")
    mc.add_argument("--water", action="store_true",
                    help="also draw per run the beams' cone (5-20 deg), latency (0-0.3 s), navigation drift "
                         "(0.1-1 %%) and a current (0-1 m/s, any direction); 2 m/s, course held over the ground")
    bt = parser.add_argument_group("battery")
    bt.add_argument("--set-name", choices=("tuning", "validation", "all"), default="all",
                    help="which cases of the battery (default all)")
    bt.add_argument("--case", action="append", default=[], metavar="NAME",
                    help="only this battery case (repeatable; names as in battery.md)")
    bt.add_argument("--seeds", type=int, default=1,
                    help="fly every battery case with noisy, dropping or spiking beams with this many seeds "
                         "(default 1)")
    bt.add_argument("--traces", action="store_true",
                    help="also draw each case's flight (seabed, its estimate, the command and the track; the "
                         "altitude error against the bound and the too-close limit; pitch; stern plane) to "
                         "OUT/traces/<case>.png")


def _default_out(name: str) -> Path:
    return new_run_dir(f"study-{name}")


def _argv_from_args(args) -> List[str]:
    """The command line of this study, rebuilt from the parsed arguments."""
    out = ["study", args.name]
    if args.out:
        out += ["--out", str(args.out)]
    for flag in ("fast", "quiet", "retry_failed", "no_baseline", "water", "traces"):
        if getattr(args, flag, False):
            out.append("--" + flag.replace("_", "-"))
    if args.engine != "fmpy":
        out += ["--engine", args.engine]
    for name in getattr(args, "parameter_set", None) or ():
        out += ["--parameter-set", name]
    if args.ssp:
        out += ["--ssp", str(args.ssp)]
    if args.name == "battery":
        out += ["--set-name", args.set_name, "--workers", str(args.workers)]
        if args.seeds != 1:
            out += ["--seeds", str(args.seeds)]
        for c in args.case:
            out += ["--case", c]
    if args.name == "montecarlo":
        if args.runs is not None:
            out += ["--runs", str(args.runs)]
        out += ["--seed", str(args.seed)]
        if args.scheduler:
            out += ["--scheduler", args.scheduler]
        else:
            out += ["--workers", str(args.workers)]
    return out


def main(args) -> int:
    from ..mission.run import ensure_built, default_ssp_path
    ssp = Path(args.ssp) if getattr(args, "ssp", None) else None
    argv = _argv_from_args(args)
    ctx = StudyContext(out=Path(args.out) if args.out else _default_out(args.name), fast=args.fast,
                       engine=args.engine, ssp=ssp, quiet=args.quiet, argv=list(argv),
                       runs=args.runs, seed=args.seed, scheduler=args.scheduler, workers=args.workers,
                       retry_failed=args.retry_failed, baseline=not args.no_baseline,
                       water=bool(getattr(args, "water", False)),
                       parameter_sets=tuple(getattr(args, "parameter_set", None) or ()),
                       set_name=getattr(args, "set_name", "all"), case_names=tuple(getattr(args, "case", ()) or ()),
                       seeds=getattr(args, "seeds", 1), traces=bool(getattr(args, "traces", False)))
    if args.name != "battery" and (getattr(args, "set_name", "all") != "all" or getattr(args, "case", None)
                                   or getattr(args, "seeds", 1) != 1 or getattr(args, "traces", False)):
        raise StudyError("--set-name, --case, --seeds and --traces apply to the battery study only")
    if args.name != "montecarlo" and (args.runs is not None or args.scheduler):
        raise StudyError("--runs and --scheduler apply to the montecarlo study only")
    if args.name == "montecarlo" and ctx.parameter_sets:
        raise StudyError("--parameter-set does not apply to the montecarlo study (it flies the mission's "
                         "default method for both systems)")
    if args.name == "battery":
        from .battery import cases as battery_cases
        try:
            battery_cases(ctx.set_name, list(ctx.case_names) or None, ctx.seeds)
        except ValueError as e:
            raise StudyError(str(e)) from None
    ensure_built(ssp or default_ssp_path())
    t0 = _time.perf_counter()
    result = run_study(args.name, ctx)
    wall = _time.perf_counter() - t0
    if args.name == "battery":
        missed = len(result.get("missed", []))
        ctx.say(f"study battery: {ctx.out} ({wall:.0f} s); {result['cases']} case(s), {missed} missing a target")
        if result.get("failed"):
            print(f"tfcosim study battery: run(s) failed: {', '.join(result['failed'])}", file=sys.stderr)
            return 3
        return 0
    if args.name == "montecarlo":
        failed = result.get("failed_runs", 0)
        ctx.say(f"study montecarlo: {ctx.out} ({wall:.0f} s); {failed} failed run(s)")
        return 3 if failed else 0
    # an unsafe run (the clearance floor broken, no contact) is a measured result of the study
    failed = [r["case"] for r in result if r.get("status") not in ("ok", "unsafe")]
    ctx.say(f"study {args.name}: {ctx.out} ({wall:.0f} s)")
    unsafe = [r["case"] for r in result if r.get("status") == "unsafe"]
    if unsafe:
        ctx.say(f"study {args.name}: unsafe (clearance below h_d / 2, no contact): {', '.join(unsafe)}")
    if failed:
        print(f"tfcosim study {args.name}: run(s) not ok: {', '.join(failed)}", file=sys.stderr)
        return 3
    return 0
