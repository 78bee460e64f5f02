"""``tfcosim simulate``: any SSP 1.0 or 2.0 system of FMI 2.0 and 3.0 co-simulation FMUs
through the multirate master (:mod:`tfcosim.cosim.simulate`)."""
from __future__ import annotations

import sys
from pathlib import Path

DESCRIPTION = ("Run an SSP 1.0 or 2.0 system (nested systems too) of FMI 2.0 and 3.0 co-simulation FMUs "
               "(any, not only ours) with the multirate master; writes results.csv, summary.json and report.html.")

EXIT_RUN_FAILED = 3
EXIT_INTERRUPTED = 130


def add_arguments(m) -> None:
    m.add_argument("ssp", help="SSP archive (.ssp), unpacked folder or .ssd file")
    m.add_argument("--stop-time", type=float, help="stop time (s); default the SSP's DefaultExperiment")
    m.add_argument("--start-time", type=float, help="start time (s); default the SSP's, else 0")
    m.add_argument("--step", type=float, help="base step (s); default the SSP's osp:FixedStepAlgorithm "
                   "or oms:FixedStepMaster, else the components' step sizes, else the FMUs' common default step")
    m.add_argument("--coupling", default="gauss-seidel", help="gauss-seidel (default) or jacobi")
    m.add_argument("--set", action="append", metavar="Component.var=value",
                   help="parameter or input value (any type); repeatable")
    m.add_argument("--parameter-set", action="append",
                   help="SSV parameter set from the SSP (name) or a file; repeatable")
    m.add_argument("--input", metavar="CSV", help="input table: time, then Component.variable columns")
    m.add_argument("--order", metavar="A,B,...", help="execution order of the components (default: data flow)")
    m.add_argument("--out", help="output folder (default: a new folder under runs/)")
    m.add_argument("--strict", action="store_true",
                   help="parameter names that match no variable, or given twice in a set, are errors "
                   "(default: warnings, and ignored)")
    m.add_argument("--record", default="outputs", metavar="outputs|all",
                   help="outputs (default): every output; all: also every input, parameter and local, "
                   "as the FMUs report them at the communication points")
    m.add_argument("--quiet", action="store_true", help="no progress bar, warnings or summary line")
    m.add_argument("--no-report", action="store_true", help="skip report.html (every output plotted, interactive)")


def main(args) -> int:
    from ..cosim.simulate import parse_sets, simulate
    from ..mission.outdir import signal_exit_code, signals
    order = [n.strip() for n in args.order.split(",")] if args.order else None
    with signals():     # SIGTERM/SIGHUP before the run as Ctrl-C; during it the master stops at the next chunk
        res = simulate(Path(args.ssp), Path(args.out) if args.out else None, stop_time=args.stop_time,
                       start_time=args.start_time, step=args.step, coupling=args.coupling,
                       sets=parse_sets(args.set), parameter_sets=list(args.parameter_set or []),
                       input_csv=Path(args.input) if args.input else None, order=order,
                       progress=not args.quiet, strict=args.strict, record=args.record)
    s, o = res.summary, res.outcome
    if not args.no_report and len(o.time) > 1:
        _write_report(res)
    if not args.quiet:
        for w in s["warnings"]:
            print(f"tfcosim simulate: warning: {w}", file=sys.stderr)
        print(f"{res.out_dir}: {s['status']}" + (f" ({o.reason})" if o.status == "terminated" else "")
              + f" | {s['sim_time_s']:g} s simulated in {s['wall_time_s']:.2f} s,"
              f" {len(o.columns)} {'columns' if args.record == 'all' else 'outputs'}, base step {s['schedule']['base_step_s']:g} s")
    if o.status in ("ok", "terminated") and not s.get("interrupted_after_run"):
        return 0
    print(f"tfcosim simulate: {o.reason}; partial results in {res.out_dir}", file=sys.stderr)
    if o.status == "interrupted" or s.get("interrupted_after_run"):
        return signal_exit_code(o.signum)      # 130 SIGINT, 143 SIGTERM, 129 SIGHUP
    return EXIT_RUN_FAILED


def _write_report(res) -> None:
    """``report.html`` (every numeric output plotted), then summary.json saying
    whether it was written; a report that fails never loses the results."""
    from ..mission.outdir import interrupt_reason, signals
    from ..plots.simreport import write_simulate_report
    from ..util.files import write_json
    s, o = res.summary, res.outcome
    try:
        with signals():
            s["report"] = "written"
            write_simulate_report(res.out_dir, o.time, o.data, res.column_types, res.components, s)
    except KeyboardInterrupt as e:    # the results are complete: say so, keep them
        o.signum = s["signal"] = getattr(e, "signum", None) or 2
        s["report"], s["interrupted_after_run"] = "interrupted", True
        note = interrupt_reason(o.signum, "while writing the report (results complete)")
        if o.status in ("ok", "terminated"):
            s["status"] = o.status = "interrupted"
            s["reason"] = o.reason = note
        else:
            s["reason"] = o.reason = f"{o.reason}; {note}"
    except Exception as e:  # noqa: BLE001 - a report must never lose a result
        s["report"], s["report_error"] = "failed", f"{type(e).__name__}: {e}"
    with signals(hold=True):
        write_json(res.out_dir / "summary.json", s)
