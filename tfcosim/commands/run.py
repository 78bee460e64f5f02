"""``tfcosim run``: one mission (default: the paper's Table 3 mission) through
:func:`tfcosim.mission.run.run_mission`; prints the summary line and the
warnings (those found before the flight on stderr), exit 0 ok, 3 a failed or
collided run, 4 an unsafe one (true clearance below ``--min-clearance``, no
contact), 128 + the signal when interrupted."""
from __future__ import annotations

import sys
from pathlib import Path

EXIT_RUN_FAILED = 3
EXIT_UNSAFE = 4
DESCRIPTION = ("Run one mission and write results.csv, summary.json and plots into --out. Warnings (the "
               "vehicle's limits against the seabed along the planned track) are printed on stderr before "
               "the flight and kept in summary.json 'warnings'. Exit status: 0 ok (settled, the clearance "
               "floor held); 2 bad input (one line, nothing written); 3 failed (FMU error, never settled "
               "into the altitude band) or collided (seabed contact); 4 unsafe (true clearance below "
               "--min-clearance, no contact); 70 internal error; 130/143/129 interrupted.")


def add_arguments(r) -> None:
    r.add_argument("--out", help="output folder; must be new or empty unless --overwrite "
                                 "(default: a new folder under runs/)")
    r.add_argument("--overwrite", action="store_true",
                   help="replace the results of an earlier run in --out")
    r.add_argument("--ssp", help="SSP file (default: built on demand in the per-user cache, "
                                 "~/.cache/tfcosim/build-<source hash>/, rebuilt when a source changed)")
    r.add_argument("--scenario", default="table3",
                   help="table3, profile2d, baseline, baseline-profile2d")
    r.add_argument("--terrain", metavar="FILE|NAME",
                   help="seabed: table3, profile2d, flat, random<n>:<seed> or a grid file "
                        "(.asc, .nc, .bag; .asc#depth for depths); default: the scenario's")
    r.add_argument("--current", metavar="FILE",
                   help="gridded current field: a NetCDF file with u (eastward) and v (northward) in m/s "
                        "on a metric or lat/lon grid, optionally with depth; interpolated in the vehicle")
    r.add_argument("--start", metavar="X,Y", help="start (m; x north, y east, in the terrain's frame); "
                                                   "default: the scenario's, or 10 %% along a grid's diagonal (a grid "
                                                   "with NODATA: along the longest straight line inside the data)")
    r.add_argument("--goal", metavar="X,Y", help="goal (m; x north, y east); "
                                                  "default: the scenario's, or 90 %% along a grid's diagonal")
    r.add_argument("--fill-nodata", metavar="M",
                   help="interpolate the grid file's NODATA holes up to M metres across (harmonic "
                        "interpolation; summary.json 'nodata' says which); default: none, a hole is no data")
    r.add_argument("--start-altitude", type=float, metavar="M",
                   help="start this high above the seabed at the start (default 40 m, or half the depth "
                        "in water shallower than 80 m)")
    r.add_argument("--heading", type=float, metavar="DEG",
                   help="start heading (deg clockwise from north: 0 north, 90 east); default: towards the goal")
    r.add_argument("--parameter-set", action="append",
                   help="extra SSV parameter set from the SSP (name) or a file; repeatable")
    r.add_argument("--altitude", metavar="M",
                   help="desired altitude h_d above the seabed (m; the extractor's and the evaluation's; "
                        "at least the hull radius 0.55 m; default 10)")
    r.add_argument("--min-clearance", metavar="M",
                   help="clearance floor (m, 0 .. h_d; default h_d / 2): a run whose true clearance fell "
                        "below it without a contact ends 'unsafe', exit 4")
    r.add_argument("--speed", type=float, metavar="M/S", help="surge speed u0 = u_ref (m/s; default 2)")
    r.add_argument("--alpha1", type=float, metavar="DEG",
                   help="forward beam angle (deg), sounders and extractor")
    r.add_argument("--alpha3", type=float, metavar="DEG",
                   help="backward beam angle (deg), sounders and extractor")
    r.add_argument("--control-rate", type=float, metavar="HZ", help="controller rate (Hz, default 50)")
    r.add_argument("--sonar-rate", type=float, metavar="HZ", help="sounders and extractor rate (Hz, default 2)")
    r.add_argument("--coupling", default="gauss-seidel", help="gauss-seidel or jacobi")
    r.add_argument("--engine", default="fmpy", help="fmpy, reference, libcosim, ecos")
    r.add_argument("--stop-time", type=float, metavar="S",
                   help="simulated time (s); default 1.1 x start-to-goal / speed; "
                        "the run ends at the goal in any case")
    r.add_argument("--set", action="append", metavar="Component.var=value",
                   help="parameter override; repeatable")
    r.add_argument("--keep-flying", action="store_true",
                   help="do not stop at a seabed contact (count contacts); the run still ends "
                        "with status collided and exit 3")
    r.add_argument("--stop-on-contact", action="store_true",
                   help="stop at the first seabed contact (the default; kept for scripts)")
    r.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    r.add_argument("--no-report", action="store_true", help="skip report.html (the interactive report)")
    r.add_argument("--quiet", action="store_true",
                   help="no progress bar; print only the output folder")


def main(args) -> int:
    from ..mission.run import RunConfig, parse_set, run_mission, signal_exit_code
    if args.keep_flying and args.stop_on_contact:
        from ..mission.runconfig import RunError
        raise RunError("--keep-flying and --stop-on-contact: choose one")
    planned = []

    def warn(w):          # a warning found before the flight: at once, on stderr
        planned.append(w)
        print(f"tfcosim run: warning: {w}", file=sys.stderr, flush=True)

    cfg = RunConfig(ssp=Path(args.ssp) if args.ssp else None, scenario=args.scenario,
                    parameter_sets=list(args.parameter_set or []),
                    speed=args.speed, alpha1=args.alpha1, alpha3=args.alpha3,
                    control_rate=args.control_rate, sonar_rate=args.sonar_rate,
                    coupling=args.coupling, engine=args.engine, stop_time=args.stop_time,
                    sets=parse_set(args.set), stop_on_contact=not args.keep_flying,
                    progress=not args.quiet, plots=not args.no_plots, report=not args.no_report, terrain=args.terrain,
                    current=args.current, start=args.start, goal=args.goal, heading=args.heading,
                    start_altitude=args.start_altitude,
                    overwrite=args.overwrite, fill_nodata=args.fill_nodata,
                    keep_columns=(), altitude=args.altitude, min_clearance=args.min_clearance,
                    on_warning=warn)
    res = run_mission(cfg, Path(args.out) if args.out else None)
    s = res.summary
    if not args.quiet:       # the flown ones (the planned ones came first, on stderr); stderr keeps the error
        for w in s.get("warnings", [])[len(planned):]:
            print(f"warning: {w}")
    if args.quiet:
        print(res.out_dir)
    else:       # the summary line last
        def f(v, fmt="{:.3f}"):
            return "n/a" if v is None else fmt.format(v)
        print(f"{res.out_dir}: {s['status']}"
              f" | max|err| {f(s['max_abs_altitude_error_m'])} m, rms {f(s['rms_altitude_error_m'])} m,"
              f" min clearance {f(s['min_clearance_m'])} m, collided {s['collided']},"
              f" goal {s['reached_goal']}, {s['sim_time_s']:.1f} s simulated in {s['wall_time_s']:.2f} s")
    if res.outcome.status == "interrupted" or s.get("interrupted_after_run"):
        print(f"tfcosim run: {res.outcome.reason}; partial results in {res.out_dir}", file=sys.stderr)
        return signal_exit_code(res.outcome.signum)
    if res.outcome.status == "unsafe":
        print(f"tfcosim run: unsafe: {res.outcome.reason}; results in {res.out_dir}", file=sys.stderr)
        return EXIT_UNSAFE
    if res.outcome.status != "ok":
        print(f"tfcosim run: {res.outcome.reason}; partial results in {res.out_dir}", file=sys.stderr)
        return EXIT_RUN_FAILED
    return 0
