"""``tfcosim simulate SSP``: run any SSP 1.0 or 2.0 system of FMI 2.0 and 3.0 co-simulation FMUs.

The same :class:`~tfcosim.cosim.master.Master` as ``tfcosim run``, with nothing
mission-specific: the base step comes from ``--step``, the SSP
(``osp:FixedStepAlgorithm``, ``oms:FixedStepMaster``), the components' step
sizes or the FMUs' common default step; parameters from the SSP (every
level of nested systems), ``--parameter-set`` and ``--set``; time-varying
inputs from ``--input CSV`` (component inputs or system input connectors,
:mod:`tfcosim.cosim.sysports`). Writes ``results.csv`` (``time``, then every
output of every component, every type, then the systems' output
connectors; with ``record="all"`` every input, parameter and local as well)
and ``summary.json`` (with the capabilities and features used per FMU).

This module imports neither ``components`` nor the mission code: a
third-party Python FMU may bundle a package of that name, and the host must
not have imported one first (all Python FMUs share this interpreter).
"""
from __future__ import annotations

import csv
import io
import math
import shutil
import tempfile
import time as _time
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from .master import COUPLINGS, InputTable, Master, MasterError, RunOutcome
from .record import RECORDS, capabilities_used
from ..util.errors import BadInput
from ..util.files import atomic_write, make_out_dir, new_run_dir, write_json
from .sysports import add_output_columns, expand_columns, expand_sets, split_name, unfed_inputs

#: more base steps than this is refused (10^9 steps at 50 Hz are 230 days)
MAX_BASE_STEPS = 10 ** 9

__all__ = ["SimulateError", "SimulateResult", "simulate", "parse_sets", "read_input_csv",
           "write_results_csv", "read_results_csv"]


class SimulateError(BadInput):
    """Bad input for ``tfcosim simulate`` (one line naming the option and the value)."""


@dataclass
class SimulateResult:
    out_dir: Path
    summary: Dict
    outcome: RunOutcome
    components: List[str]            #: the components, in the system's order
    column_types: Dict[str, str]     #: column -> FMI type


def parse_sets(items: Sequence[str]) -> Dict[Tuple[str, str], str]:
    """``["gain.k=2", "label.text=hello world"]`` -> ``{("gain", "k"): "2", ...}``.
    The value is kept as text (converted to the variable's type by the master);
    surrounding whitespace is dropped except inside a String in quotes
    (``--set 'c.s=" padded "'``)."""
    out = {}
    for it in items or ():
        key, sep, value = it.partition("=")
        comp, dot, var = key.partition(".")
        if not sep or not dot or not comp.strip() or not var.strip():
            raise SimulateError(f"--set {it!r}: expected Component.variable=value")
        value = value.strip()
        if len(value) >= 2 and value[0] == value[-1] == '"':
            value = value[1:-1]
        out[(comp.strip(), var.strip())] = value
    return out


_split_column = split_name


def read_input_csv(path: Path, components: Sequence[str], desc=None) -> InputTable:
    """Read an input table: a header ``time,Component.variable,...`` and one
    row per sample; values stay text until the master types them. A time
    given twice is a step (the second row holds the value after it). With
    ``desc``, a column may name a system input connector (``u``,
    ``inner.u``): it feeds every component input behind it."""
    path = Path(path)
    label = f"--input {path}"
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise SimulateError(f"{label}: no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise SimulateError(f"{label}: cannot read ({e})") from None
    rows = [r for r in csv.reader(io.StringIO(text)) if r and any(c.strip() for c in r)]
    if not rows:
        raise SimulateError(f"{label}: empty file")
    header = [h.strip() for h in rows[0]]
    if header[0] != "time":
        raise SimulateError(f"{label}: the first column must be 'time', not {header[0]!r}")
    if len(header) < 2:
        raise SimulateError(f"{label}: no input columns besides time")
    if len(rows) < 2:
        raise SimulateError(f"{label}: no rows")
    if len(set(header[1:])) != len(header) - 1:
        twice = next(h for h in header[1:] if header[1:].count(h) > 1)
        raise SimulateError(f"{label}: column {twice!r} given twice")
    ports = desc if desc is not None else _NoPorts()
    expand_columns(header[1:], {h: [] for h in header[1:]}, ports, components, label, SimulateError)
    times = []
    for i, r in enumerate(rows[1:], start=2):
        if len(r) != len(header):
            raise SimulateError(f"{label}: row {i} has {len(r)} fields, the header {len(header)}")
        try:
            t = float(r[0])
        except ValueError:
            raise SimulateError(f"{label}: row {i}: time {r[0]!r} is not a number") from None
        if not math.isfinite(t):
            raise SimulateError(f"{label}: row {i}: time {r[0]!r} is not finite")
        if times and t < times[-1]:
            raise SimulateError(f"{label}: row {i}: time {r[0].strip()} is smaller than the previous "
                                f"{times[-1]:g} (time must not decrease; a repeated time is a step)")
        if len(times) >= 2 and t == times[-1] == times[-2]:
            raise SimulateError(f"{label}: row {i}: time {r[0].strip()} appears more than twice")
        times.append(t)
    by_name = {h: [r[j + 1] for r in rows[1:]] for j, h in enumerate(header[1:])}   # Strings keep their spaces
    columns = expand_columns(header[1:], by_name, ports, components, label, SimulateError)
    return InputTable(time=np.array(times), columns=columns, source=label)


class _NoPorts:
    ports: Dict = {}


def _fmt_value(x, type_: str) -> str:
    if type_ == "String":
        return '"' + str(x).replace('"', '""') + '"'
    if type_ == "Real":
        return repr(float(x))
    return str(int(x))


def write_results_csv(path: Path, outcome: RunOutcome, types: Dict[str, str]) -> None:
    """``time`` then every output column; Reals with 17 significant digits
    (``repr``: a round trip is exact), Integers, Enumerations and Booleans
    (1/0) as integers, Strings always in double quotes (``""`` inside)."""
    cols = list(outcome.columns)

    def w(f):
        wr = csv.writer(f, lineterminator="\n")
        wr.writerow(["time", *cols])
        series = [(outcome.data[c], types.get(c, "Real")) for c in cols]
        for k, t in enumerate(outcome.time):
            f.write(",".join([repr(float(t))] + [_fmt_value(v[k], ty) for v, ty in series]) + "\n")

    atomic_write(path, w)


def read_results_csv(path: Path) -> Dict[str, List[str]]:
    """``results.csv`` back as ``column -> list of text fields`` (quotes removed)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    return {h: [r[i] for r in rows[1:]] for i, h in enumerate(header)}


def _new_out_dir(name: str) -> Path:
    safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name) or "system"
    return new_run_dir(f"simulate-{safe}")


def _header(path) -> List[str]:
    """The column names of an input table (already read and checked)."""
    with open(path, encoding="utf-8-sig", newline="") as f:
        return [h.strip() for h in next(csv.reader(f))[1:]]


def _step_source(source: str, desc, step) -> str:
    """Where the base step came from, naming the SSD annotation it was read from."""
    if step is not None:
        return "--step"
    if source.startswith("system description") and getattr(desc, "base_step_source", None):
        return f"system description ({desc.base_step_source})"
    return source


def _positive(value, option: str) -> float:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise SimulateError(f"{option} {value!r}: must be a positive number of seconds")
    return float(value)


def _write_held(out_dir: Path, outcome: RunOutcome, summary: dict, types: Dict[str, str]) -> None:
    """results.csv and summary.json, whole: a signal meanwhile waits for them
    (a second one raises at once), then is recorded in summary.json."""
    from .observers import SigintGuard
    guard = SigintGuard()
    try:
        write_results_csv(out_dir / "results.csv", outcome, types)
        write_json(out_dir / "summary.json", summary)
    finally:
        guard.restore()
    if guard.hit:
        note = guard.reason(outcome.t_end).replace(f" at t={outcome.t_end:g} s", "")
        note += " while the results were written (results complete)"
        summary["interrupted_after_run"], summary["signal"] = True, guard.signum
        outcome.signum = guard.signum
        if outcome.status in ("ok", "terminated"):
            summary["status"] = outcome.status = "interrupted"
            summary["reason"] = outcome.reason = note
        else:
            summary["reason"] = outcome.reason = f"{outcome.reason}; {note}"
        write_json(out_dir / "summary.json", summary)


def _summary(ssp: Path, desc, master: Master, outcome: RunOutcome, step, times, parameter_sets, sets,
             input_csv, unfed: List[str]) -> Dict:
    """``summary.json`` of a run: outcome, columns with their types and
    causalities, the schedule and tick loop, the system's ports, what each
    FMU declares and which features the run used of it, and the warnings."""
    t0, t1, wall = times
    schedule = master.schedule()
    schedule["base_step_source"] = _step_source(master.base_step_source, desc, step)
    schedule["loops"] = [list(loop) for loop in master.loops]
    ports = {n: {"kind": p.kind, "feeds": [f"{c}.{v}" for c, v, *_ in p.targets]}
             if p.source is None else {"kind": p.kind, "shows": f"{p.source[0]}.{p.source[1]}"}
             for n, p in desc.ports.items()}
    return {
        "ssp": str(ssp), "system": desc.name,
        "status": outcome.status, "reason": outcome.reason,
        "start_time": t0, "stop_time": t1, "t_end": outcome.t_end,
        "sim_time_s": outcome.t_end - t0, "wall_time_s": wall,
        "rows": int(len(outcome.time)), "record": master.record, "columns": list(outcome.columns),
        "column_types": {c: master.column_types[c] for c in outcome.columns},
        "column_causality": {c: master.column_causality.get(c, "output") for c in outcome.columns},
        "parameter_sets": list(parameter_sets),
        "sets": {f"{c}.{v}": str(x) for (c, v), x in (sets or {}).items()},
        "input": str(input_csv) if input_csv is not None else None,
        "schedule": schedule, "tick_loop": master.tick_loop_used,
        "system_ports": ports,
        "fmus": capabilities_used(master),
        "warnings": list(desc.warnings) + list(master.warnings) + unfed,
    }


def _times(ssp: Path, desc, start_time, stop_time) -> Tuple[float, float]:
    """The start and stop times: the options, else the SSD's default experiment."""
    t0 = desc.start_time if start_time is None else start_time
    if not (isinstance(t0, (int, float)) and math.isfinite(t0)):
        raise SimulateError(f"--start-time {t0!r}: must be a finite number of seconds")
    t1 = stop_time if stop_time is not None else desc.stop_time
    if t1 is None:
        raise SimulateError(f"SSP {ssp}: no stop time (DefaultExperiment stopTime); give --stop-time")
    if not (isinstance(t1, (int, float)) and math.isfinite(t1) and t1 > t0):
        raise SimulateError(f"--stop-time {t1!r}: must be a finite time after the start time {t0:g} s")
    return t0, t1


def _base_steps(t0: float, t1: float, base_step: float) -> float:
    """The number of base steps from t0 to t1: a whole number, at most
    :data:`MAX_BASE_STEPS`."""
    n = (t1 - t0) / base_step
    if n > MAX_BASE_STEPS:
        raise SimulateError(f"--stop-time {t1:g}: {t1 - t0:g} s in base steps of {base_step:g} s is "
                            f"{n:.3g} steps, more than {MAX_BASE_STEPS:.0e}; give a larger --step or a "
                            "shorter --stop-time")
    if abs(n - round(n)) > 1e-9 * max(1.0, abs(n)):
        raise SimulateError(f"--stop-time {t1:g}: {t1 - t0:g} s is not a whole number of base steps "
                            f"({base_step:g} s)")
    return n


def simulate(ssp: Path, out_dir: Optional[Path] = None, *, stop_time: Optional[float] = None,
             start_time: Optional[float] = None, step: Optional[float] = None,
             coupling: str = "gauss-seidel", sets: Optional[Dict[Tuple[str, str], object]] = None,
             parameter_sets: Sequence[str] = (), input_csv: Optional[Path] = None,
             order: Optional[Sequence[str]] = None, progress: bool = False,
             strict: bool = False, observers: Sequence = (), record: str = "outputs") -> SimulateResult:
    """Run an SSP system (1.0 or 2.0) and write ``results.csv`` and
    ``summary.json`` into ``out_dir`` (default a new folder under ``runs/``).

    Bad input (a missing or malformed SSP, an unknown variable, a value of
    the wrong type, no base step, a step that is not a multiple of the base,
    a bad input table, an FMU refusing its parameters before the first step)
    raises a ``ValueError`` subclass with one line, and leaves no folder or
    file behind. A failure during the run is reported in the result
    (``status`` failed) with the rows up to it written.

    ``strict``: parameter names that match no variable, or that a set names
    twice, are errors; by default they are warnings (``summary.json``
    ``warnings``) and ignored, as the SSP standard says. ``observers``: the
    master's (called every chunk with the rows so far, e.g. a test's hook).

    SIGINT, SIGTERM and SIGHUP stop the run at the next chunk (``interrupted``,
    the rows so far written); while the files are written they wait until
    both are whole. More than :data:`MAX_BASE_STEPS` base steps is refused.

    ``record``: ``"outputs"`` (every output), or ``"all"``: every input,
    parameter and local too, as the FMUs report them at the communication
    points (:mod:`tfcosim.cosim.record`).
    """
    from .. import ssp as sspmod

    ssp = Path(ssp)
    if not ssp.exists():
        raise SimulateError(f"SSP {ssp}: no such file")
    if coupling not in COUPLINGS:
        raise SimulateError(f"--coupling {coupling!r}: choose one of {', '.join(COUPLINGS)}")
    if step is not None:
        _positive(step, "--step")
    if record not in RECORDS:
        raise SimulateError(f"--record {record!r}: choose one of {', '.join(RECORDS)}")
    tmp = Path(tempfile.mkdtemp(prefix="tfcosim_ssp_"))
    created = None
    try:
        desc = sspmod.read_ssp(ssp, list(parameter_sets) or None, extract_dir=tmp, strict=strict)
        names = [c.name for c in desc.components]
        if not names:
            raise SimulateError(f"SSP {ssp}: the system has no components")
        set_names = [f"{c}.{v}" for c, v in (sets or {})]
        values = expand_sets(dict(zip(set_names, (sets or {}).values())), desc, names, SimulateError)
        t0, t1 = _times(ssp, desc, start_time, stop_time)
        table = read_input_csv(Path(input_csv), names, desc) if input_csv is not None else None
        table_names = _header(input_csv) if input_csv is not None else []
        master = Master(desc, coupling=coupling, base_step=step, parameters=values,
                        order=order, inputs=table, strict_parameters=strict, record=record)
        n = _base_steps(t0, t1, master.base_step)
        out_dir = Path(out_dir) if out_dir else _new_out_dir(desc.name or ssp.stem)
        created = make_out_dir(out_dir, SimulateError)
        wall0 = _time.perf_counter()
        try:
            outcome = master.run(t1, start_time=t0, progress=progress, observers=observers)
        except MemoryError as e:       # the rows are held in memory: too many for this machine
            raise SimulateError(f"--stop-time {t1:g}: {n:.3g} base steps of every output do not fit in memory "
                                f"({e}); give a larger --step or a shorter --stop-time") from None
        wall = _time.perf_counter() - wall0
        if outcome.status == "failed" and not len(outcome.time):
            # refused before the first step (parameters, initial inputs): bad input
            raise SimulateError(outcome.reason)
        add_output_columns(outcome, master.column_types, desc)
        summary = _summary(ssp, desc, master, outcome, step, (t0, t1, wall), parameter_sets, sets, input_csv,
                           unfed_inputs(desc, table_names, set_names))
        summary["signal"] = outcome.signum
        _write_held(out_dir, outcome, summary, master.column_types)
        created = None
        return SimulateResult(out_dir, summary, outcome, names, dict(master.column_types))
    except MasterError as e:
        raise SimulateError(str(e)) from None
    finally:
        if created is not None:
            shutil.rmtree(created, ignore_errors=True)
        shutil.rmtree(tmp, ignore_errors=True)
