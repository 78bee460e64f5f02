"""``tfcosim report RUN_DIR... [--out FILE]``: one self-contained HTML page
for one or several run folders, their views overlaid with a colour and a
legend group per run (:mod:`tfcosim.plots.report`)."""
from __future__ import annotations

from pathlib import Path

DESCRIPTION = ("Write one interactive HTML report for one or several `tfcosim run` folders "
               "(time series, track over the seabed and profile overlaid, a legend per run); "
               "it opens offline in any browser.")


def add_arguments(p) -> None:
    p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="a folder written by `tfcosim run`")
    p.add_argument("--out", metavar="FILE",
                   help="the HTML file to write (default: report.html in RUN_DIR for one run, "
                        "compare.html in the current folder for several)")
    p.add_argument("--quiet", action="store_true", help="print nothing")


def main(args) -> int:
    from ..plots.report import REPORT_NAME, ReportError, write_run_report
    dirs = [Path(d) for d in args.run_dirs]
    for d in dirs:
        if not d.is_dir():
            raise ReportError(f"{d}: no such run folder")
    out = Path(args.out) if args.out else (dirs[0] / REPORT_NAME if len(dirs) == 1 else Path("compare.html"))
    if out.is_dir():
        raise ReportError(f"--out {out}: is a folder; give a file name")
    if not out.parent.is_dir() and str(out.parent) not in ("", "."):
        raise ReportError(f"--out {out}: the folder {out.parent} does not exist")
    write_run_report(out, dirs)
    if not args.quiet:
        print(out)
    return 0
