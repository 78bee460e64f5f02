"""What every study shares: its context (output folder, engine, options),
its one-line input error, and its tables — ``metrics.csv`` (one row per
case, exact floats) and the Markdown tables of ``metrics.md``.

Used by :mod:`tfcosim.studies` and :mod:`tfcosim.studies.montecarlo`; it imports
neither (studies import the Monte Carlo, never the reverse).
"""
from __future__ import annotations

import csv
import math
import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from ..util.errors import BadInput
from ..util.files import atomic_write

__all__ = ["StudyError", "StudyContext", "write_table", "read_table", "markdown_table", "fmt",
           "command_line"]


class StudyError(BadInput):
    """Bad study input (one line)."""


@dataclass
class StudyContext:
    """Where a study writes and how it runs its missions."""

    out: Path
    fast: bool = False
    engine: str = "fmpy"
    ssp: Optional[Path] = None
    quiet: bool = False
    argv: Sequence[str] = ()
    # Monte Carlo
    runs: Optional[int] = None
    seed: int = 0
    scheduler: Optional[str] = None
    workers: int = 2
    retry_failed: bool = False
    baseline: bool = True
    #: draw the beams' cone, latency, navigation drift and current per run (``--water``)
    water: bool = False
    #: parameter sets applied to every case before its own (``--parameter-set``)
    parameter_sets: Sequence[str] = ()
    # battery: which set (tuning, validation, all) and which cases (empty: all of the set)
    set_name: str = "all"
    case_names: Sequence[str] = ()
    seeds: int = 1
    #: battery: write each case's figure to ``out/traces/<case>.png``
    traces: bool = False

    def say(self, msg: str) -> None:
        if not self.quiet:
            print(msg, flush=True)


def command_line(ctx: StudyContext) -> str:
    """The study's command line as a user would type it."""
    return "tfcosim " + " ".join(shlex.quote(a) for a in ctx.argv) if ctx.argv else "tfcosim study"


def fmt(v, nd: int = 2) -> str:
    """A table cell: ``n/a`` for missing or non-finite, yes/no, ``nd`` decimals."""
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "n/a"
        return f"{v:.{nd}f}"
    return str(v)


def _columns(rows: Sequence[Mapping[str, object]]) -> List[str]:
    cols: List[str] = []
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    return cols


def write_table(path: Path, rows: Sequence[Mapping[str, object]], columns: Optional[Sequence[str]] = None) -> None:
    """CSV with one row per case (``None`` -> empty cell; floats with 17 digits)."""
    cols = list(columns) if columns else _columns(rows)

    def cell(v):
        if v is None:
            return ""
        if isinstance(v, float):
            return repr(v)
        return v

    def w(f):
        wr = csv.writer(f)
        wr.writerow(cols)
        for r in rows:
            wr.writerow([cell(r.get(c)) for c in cols])

    atomic_write(Path(path), w)


def read_table(path: Path) -> List[Dict[str, object]]:
    """Read a table written by :func:`write_table` (numbers parsed)."""
    def parse(v: str):
        if v == "":
            return None
        if v in ("True", "False"):
            return v == "True"
        try:
            return int(v)
        except ValueError:
            pass
        try:
            return float(v)
        except ValueError:
            return v
    with open(path, newline="") as f:
        return [{k: parse(v) for k, v in r.items()} for r in csv.DictReader(f)]


def markdown_table(rows: Sequence[Mapping[str, object]], columns: Sequence[Tuple[str, str]]) -> str:
    """``columns``: (key, header) pairs."""
    lines = ["| " + " | ".join(h for _, h in columns) + " |",
             "|" + "|".join("---" for _ in columns) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(fmt(r.get(k)) for k, _ in columns) + " |")
    return "\n".join(lines) + "\n"
