"""``tfcosim`` command line (SPEC §4).

Subcommands register ``execute`` with ``set_defaults``; imports are lazy so
``tfcosim --help`` is instant. Library code raises typed errors; only this
module prints them (one line) and turns them into exit codes.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

__all__ = ["main"]

EXIT_BAD_INPUT = 2
EXIT_RUN_FAILED = 3
EXIT_INTERRUPTED = 130      #: SIGINT; SIGTERM 143, SIGHUP 129 (128 + the signal number)


def _cmd_build(args) -> int:
    from .build import build_all
    paths = build_all(Path(args.out), quiet=args.quiet)
    if not args.quiet:
        for p in paths:
            print(p)
    return 0


def _cmd_validate(args) -> int:
    from .build import validate_fmus
    fmus = [Path(p) for p in args.fmus] or sorted((Path(args.out or "build") / "fmus").glob("*.fmu"))
    if not fmus and args.out is None:   # no ./build: the build `tfcosim run` uses (per-user cache)
        from .run import default_ssp_path, ensure_built
        ssp = ensure_built(default_ssp_path(), quiet=False)
        fmus = sorted((ssp.parent / "fmus").glob("*.fmu"))
    if not fmus:
        raise FileNotFoundError(f"no FMUs in {Path(args.out or 'build') / 'fmus'}; run `tfcosim build` first")
    problems = validate_fmus(fmus)
    n = 0
    for name, errs in problems.items():
        print(f"{name}: {'OK' if not errs else f'{len(errs)} problem(s)'}")
        for e in errs:
            print(f"  - {e}")
        n += len(errs)
    return min(n, 100)


def _cmd_run(args) -> int:
    from .run import RunConfig, parse_set, run_mission, signal_exit_code
    if args.keep_flying and args.stop_on_contact:
        raise ValueError("--keep-flying and --stop-on-contact: choose one")
    cfg = RunConfig(ssp=Path(args.ssp) if args.ssp else None, scenario=args.scenario,
                    parameter_sets=list(args.parameter_set or []),
                    speed=args.speed, alpha1=args.alpha1, alpha3=args.alpha3,
                    control_rate=args.control_rate, sonar_rate=args.sonar_rate,
                    coupling=args.coupling, engine=args.engine, stop_time=args.stop_time,
                    sets=parse_set(args.set), stop_on_contact=not args.keep_flying,
                    progress=not args.quiet, plots=not args.no_plots, terrain=args.terrain,
                    start=args.start, goal=args.goal, overwrite=args.overwrite,
                    keep_columns=())
    res = run_mission(cfg, Path(args.out) if args.out else None)
    s = res.summary
    if args.quiet:
        print(res.out_dir)
    else:
        def f(v, fmt="{:.3f}"):
            return "n/a" if v is None else fmt.format(v)
        print(f"{res.out_dir}: {s['status']}"
              f" | max|err| {f(s['max_abs_altitude_error_m'])} m, rms {f(s['rms_altitude_error_m'])} m,"
              f" min clearance {f(s['min_clearance_m'])} m, collided {s['collided']},"
              f" goal {s['reached_goal']}, {s['sim_time_s']:.1f} s simulated in {s['wall_time_s']:.2f} s")
    if res.outcome.status == "interrupted" or s.get("interrupted_after_run"):
        print(f"tfcosim run: {res.outcome.reason}; partial results in {res.out_dir}", file=sys.stderr)
        return signal_exit_code(res.outcome.signum)
    if res.outcome.status != "ok":
        print(f"tfcosim run: {res.outcome.reason}; partial results in {res.out_dir}", file=sys.stderr)
        return EXIT_RUN_FAILED
    return 0


def _cmd_simulate(args) -> int:
    from .simulate import parse_sets, simulate
    order = [n.strip() for n in args.order.split(",")] if args.order else None
    res = simulate(Path(args.ssp), Path(args.out) if args.out else None, stop_time=args.stop_time,
                   start_time=args.start_time, step=args.step, coupling=args.coupling,
                   sets=parse_sets(args.set), parameter_sets=list(args.parameter_set or []),
                   input_csv=Path(args.input) if args.input else None, order=order,
                   progress=not args.quiet, release_host_components=True)
    s, o = res.summary, res.outcome
    if not args.quiet:
        for w in s["warnings"]:
            print(f"tfcosim simulate: warning: {w}", file=sys.stderr)
        print(f"{res.out_dir}: {s['status']}" + (f" ({o.reason})" if o.status == "terminated" else "")
              + f" | {s['sim_time_s']:g} s simulated in {s['wall_time_s']:.2f} s,"
              f" {len(o.columns)} outputs, base step {s['schedule']['base_step_s']:g} s")
    if o.status in ("ok", "terminated"):
        return 0
    print(f"tfcosim simulate: {o.reason}; partial results in {res.out_dir}", file=sys.stderr)
    return EXIT_INTERRUPTED if o.status == "interrupted" else EXIT_RUN_FAILED


def _cmd_study(args) -> int:
    from . import studies
    return studies.main(args)


def _cmd_bench(args) -> int:
    from benchmarks.run import main as bench_main
    return bench_main(args)


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """Defaults in the help text (only where there is one)."""

    def _get_help_string(self, action):
        if action.default in (None, False, [], argparse.SUPPRESS) or "default" in (action.help or ""):
            return action.help
        return super()._get_help_string(action)


def _version() -> str:
    try:
        from importlib.metadata import version
        return version("tfcosim")
    except Exception:  # noqa: BLE001 - a source tree without metadata
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="tfcosim", allow_abbrev=False, formatter_class=_Help,
        description="Terrain-following AUV co-simulation (four FMI 2.0 FMUs, SSP 1.0, multirate fmpy master).",
        epilog="`tfcosim run` with no option builds what is missing and runs the paper's Table 3 mission.")
    p.add_argument("--version", action="version", version=f"tfcosim {_version()}")
    sub = p.add_subparsers(dest="command", required=True,
                           parser_class=lambda **kw: argparse.ArgumentParser(
                               allow_abbrev=False, formatter_class=_Help, **kw))

    b = sub.add_parser("build", help="build the four FMUs and build/terrain_following.ssp")
    b.add_argument("--out", default="build", help="output folder (default: build)")
    b.add_argument("--quiet", action="store_true")
    b.set_defaults(execute=_cmd_build)

    v = sub.add_parser("validate", help="run fmpy's validation on the built FMUs")
    v.add_argument("fmus", nargs="*", help="FMU files (default: build/fmus/*.fmu, else the FMUs "
                                           "`tfcosim run` uses, from the per-user cache)")
    v.add_argument("--out", help="build folder whose fmus/ to validate (default: build)")
    v.set_defaults(execute=_cmd_validate)

    r = sub.add_parser("run", help="run a mission (default: the paper's Table 3 mission)")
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
    r.add_argument("--start", metavar="X,Y", help="start (m; x north, y east, in the terrain's frame); "
                                                   "default: the scenario's, or 10 %% along a grid's diagonal")
    r.add_argument("--goal", metavar="X,Y", help="goal (m; x north, y east); "
                                                  "default: the scenario's, or 90 %% along a grid's diagonal")
    r.add_argument("--parameter-set", action="append",
                   help="extra SSV parameter set from the SSP (name) or a file; repeatable")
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
    r.add_argument("--quiet", action="store_true",
                   help="no progress bar; print only the output folder")
    r.set_defaults(execute=_cmd_run)

    m = sub.add_parser("simulate", help="run any SSP 1.0 system of FMI 2.0 co-simulation FMUs",
                       description="Run an SSP 1.0 system of FMI 2.0 co-simulation FMUs (any, not only "
                                   "ours) with the multirate master; writes results.csv and summary.json.")
    m.add_argument("ssp", help="SSP archive (.ssp), unpacked folder or .ssd file")
    m.add_argument("--stop-time", type=float, help="stop time (s); default the SSP's DefaultExperiment")
    m.add_argument("--start-time", type=float, help="start time (s); default the SSP's, else 0")
    m.add_argument("--step", type=float, help="base step (s); default the SSP's osp:FixedStepAlgorithm, "
                   "else the components' step sizes, else the FMUs' common default step")
    m.add_argument("--coupling", default="gauss-seidel", help="gauss-seidel (default) or jacobi")
    m.add_argument("--set", action="append", metavar="Component.var=value",
                   help="parameter or input value (any type); repeatable")
    m.add_argument("--parameter-set", action="append",
                   help="SSV parameter set from the SSP (name) or a file; repeatable")
    m.add_argument("--input", metavar="CSV", help="input table: time, then Component.variable columns")
    m.add_argument("--order", metavar="A,B,...", help="execution order of the components (default: data flow)")
    m.add_argument("--out", help="output folder (default: a new folder under runs/)")
    m.add_argument("--quiet", action="store_true", help="no progress bar, warnings or summary line")
    m.set_defaults(execute=_cmd_simulate)

    try:
        from .studies import add_arguments
    except ImportError:
        add_arguments = None
    if add_arguments is not None:
        s = sub.add_parser("study", help="paper studies and sweeps")
        add_arguments(s)
        s.set_defaults(execute=_cmd_study)
    try:
        from benchmarks.run import add_arguments as bench_arguments
    except ImportError:
        bench_arguments = None
    if bench_arguments is not None:
        k = sub.add_parser("bench", help="benchmarks side by side")
        bench_arguments(k)
        k.set_defaults(execute=_cmd_bench)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    for i in range(len(argv) - 1):   # `--start -400,-400`: a negative X is a value, not an option
        if argv[i] in ("--start", "--goal") and argv[i + 1][:2].lstrip("-")[:1].isdigit():
            argv[i:i + 2] = [f"{argv[i]}={argv[i + 1]}", ""]
    argv = [a for a in argv if a != ""]
    args, extra = parser.parse_known_args(argv)
    if extra:   # the subcommand's usage, not the top-level one
        subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        subs.choices[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        return args.execute(args)
    except KeyboardInterrupt as e:
        signum = getattr(e, "signum", None)
        what = "interrupted" if signum is None else f"interrupted by signal {signum}"
        print(f"tfcosim {args.command}: {what}", file=sys.stderr)
        return 128 + (signum or 2)
    except (ValueError, KeyError, FileNotFoundError, OSError) as e:
        print(f"tfcosim {args.command}: {_one_line(e)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as e:  # noqa: BLE001 - a bug must still end in one line and a status
        if os.environ.get("TFCOSIM_TRACEBACK"):
            raise
        print(f"tfcosim {args.command}: internal error: {type(e).__name__}: {_one_line(e)} "
              "(set TFCOSIM_TRACEBACK=1 for the traceback)", file=sys.stderr)
        return EXIT_RUN_FAILED


def _one_line(e: BaseException) -> str:
    """The first line of an exception's message (KeyError quotes removed)."""
    text = str(e).strip()
    msg = text.splitlines()[0] if text else type(e).__name__
    return msg.strip("'\"") if isinstance(e, KeyError) else msg


if __name__ == "__main__":
    sys.exit(main())


def entry() -> None:
    """Console-script entry point: :func:`main`, then exit.

    pythonfmu 0.7's runtime finalises its embedded interpreter state from
    C++ static destructors; after an FMU failed (fmi2Fatal) that teardown
    has been seen to abort the process with a heap error *after* our
    one-line message and files were complete (docs/fmus.md). Once an FMU
    was loaded we therefore flush and leave with ``os._exit``, so the exit
    status is ours. Every result file is closed by then (atomic writes).
    """
    import os
    code = main()
    from .master import fmus_were_loaded
    if fmus_were_loaded():
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)
