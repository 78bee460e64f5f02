"""Paper studies and sweeps: ``tfcosim study <name>``.

Every study is one command that runs a set of missions through
:func:`tfcosim.run.run_mission` (engine ``fmpy`` by default: the four FMUs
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
           dropout on dask.distributed (:mod:`tfcosim.montecarlo`)
========== ===================================================================

``--fast`` shortens every run (and trims the sweeps) for tests.

Metrics (:func:`compute_metrics`, evaluated on the 50 Hz rows of
``results.csv``): errors are ``altitude_true - h_d`` after settling (the
first sample with ``|error| < 1 m``, SPEC §4); ``min_clearance_m``,
contacts (true altitude below the hull radius) and bottom-lock losses over
the whole run; stern-plane activity after settling: ``ds_sat_frac`` (fraction
of samples with ``|delta_s|`` at its limit), ``ds_flips_per_s`` (sign
changes of ``delta_s`` per second), ``ds_mean_rate_deg_s`` (mean
``|d delta_s / dt|``, i.e. total variation per second), ``ds_rms_deg``;
pitch ``pitch_rms_deg``, ``pitch_max_deg`` after settling.
"""
from __future__ import annotations

import csv
import math
import shlex
import sys
import time as _time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from components.vehicle import VehicleParams

from .evaluate import HULL_RADIUS_M, SETTLE_BAND_M, onsets, saturation_fraction
from .results import atomic_write, new_run_dir, write_json

__all__ = ["STUDIES", "StudyError", "StudyContext", "Case", "compute_metrics", "run_cases",
           "write_table", "read_table", "add_arguments", "main", "run_study",
           "PAPER_GAINS", "GAINS_2HZ", "PROFILE2D_WINDOWS", "CONTROL_RATES"]

STUDIES = ("speeds", "angles", "table3", "baseline", "rates", "montecarlo")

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
DEFAULT_DELTA_S_MAX = VehicleParams.delta_s_max   # rad, the vehicle's default fin limit


class StudyError(ValueError):
    """Bad study input (one line)."""


# ---------------------------------------------------------------------------
# metrics
# ---------------------------------------------------------------------------
def _f(v) -> Optional[float]:
    v = float(v)
    return v if math.isfinite(v) else None


def compute_metrics(data: Mapping[str, np.ndarray], h_d: float = 10.0,
                    delta_s_max: float = DEFAULT_DELTA_S_MAX,
                    windows: Optional[Mapping[str, Tuple[float, float]]] = None) -> Dict[str, object]:
    """Metrics of one run from its result columns (as in ``results.csv``).

    ``data`` needs ``time``, ``altitude_true`` and, when present, uses
    ``controller.delta_s``, ``extractor.bottom_lock`` and ``vehicle.x``
    (for ``windows``: name -> (x_min, x_max), metrics over the samples with
    the vehicle inside, after settling, prefixed ``<name>_``).
    """
    t = np.asarray(data["time"], float)
    alt = np.asarray(data["altitude_true"], float)
    err = alt - h_d
    inside = np.flatnonzero(np.abs(err) < SETTLE_BAND_M)
    k = int(inside[0]) if inside.size else len(t)
    e = err[k:]
    out: Dict[str, object] = {
        "settle_time_s": _f(t[k]) if k < len(t) else None,
        "max_abs_err_m": _f(np.max(np.abs(e))) if e.size else None,
        "max_above_m": _f(np.max(e)) if e.size else None,
        "max_below_m": _f(-np.min(e)) if e.size else None,
        "rms_err_m": _f(np.sqrt(np.mean(e * e))) if e.size else None,
        "min_clearance_m": _f(np.min(alt)) if alt.size else None,
    }
    contact = alt < HULL_RADIUS_M
    out["collided"] = bool(contact.any())
    out["contact_events"] = onsets(contact)
    ds = data.get("controller.delta_s")
    if ds is not None and len(ds) > k + 1:
        d = np.asarray(ds, float)[k:]
        dur = float(t[-1] - t[k])
        sgn = np.sign(d)
        out["ds_sat_frac"] = _f(saturation_fraction(d, delta_s_max))
        out["ds_flips_per_s"] = _f(np.count_nonzero(sgn[1:] * sgn[:-1] < 0) / dur)
        out["ds_mean_rate_deg_s"] = _f(np.degrees(np.sum(np.abs(np.diff(d)))) / dur)
        out["ds_rms_deg"] = _f(np.degrees(np.sqrt(np.mean(d * d))))
    else:
        out.update(ds_sat_frac=None, ds_flips_per_s=None, ds_mean_rate_deg_s=None, ds_rms_deg=None)
    th = data.get("vehicle.theta")
    if th is not None and len(th) > k:
        th = np.asarray(th, float)[k:]
        out["pitch_rms_deg"] = _f(np.degrees(np.sqrt(np.mean(th * th))))
        out["pitch_max_deg"] = _f(np.degrees(np.max(np.abs(th))))
    else:
        out["pitch_rms_deg"] = out["pitch_max_deg"] = None
    lock = data.get("extractor.bottom_lock")
    if lock is not None and len(lock):
        lost = np.asarray(lock, float) < 0.5
        out["lock_loss_events"] = onsets(lost)
        out["lock_lost_frac"] = _f(np.mean(lost))
    else:
        out["lock_loss_events"], out["lock_lost_frac"] = 0, None
    if windows:
        x = np.asarray(data["vehicle.x"], float)
        after = np.arange(len(t)) >= k
        for name, (a, b) in windows.items():
            m = after & (x >= a) & (x <= b)
            ew, aw = err[m], alt[m]
            out[f"{name}_max_abs_err_m"] = _f(np.max(np.abs(ew))) if ew.size else None
            out[f"{name}_max_below_m"] = _f(-np.min(ew)) if ew.size else None
            out[f"{name}_min_clearance_m"] = _f(np.min(aw)) if aw.size else None
            if ds is not None and ew.size:
                out[f"{name}_ds_sat_frac"] = _f(saturation_fraction(np.asarray(ds, float)[m], delta_s_max))
            else:
                out[f"{name}_ds_sat_frac"] = None
    return out


# ---------------------------------------------------------------------------
# cases and their runs
# ---------------------------------------------------------------------------
@dataclass
class Case:
    """One mission of a study: a folder name, the columns that describe it
    in the table, and what :class:`tfcosim.run.RunConfig` needs."""

    name: str
    labels: Dict[str, object]
    scenario: str = "table3"
    parameter_sets: List[str] = field(default_factory=list)
    speed: Optional[float] = None
    control_rate: Optional[float] = None
    sets: Dict[Tuple[str, str], object] = field(default_factory=dict)
    stop_time: Optional[float] = None
    windows: Optional[Dict[str, Tuple[float, float]]] = None


@dataclass
class StudyContext:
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
    #: parameter sets applied to every case before its own (``--parameter-set``)
    parameter_sets: Sequence[str] = ()

    def say(self, msg: str) -> None:
        if not self.quiet:
            print(msg, flush=True)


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
    from .run import RunConfig, run_mission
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
        row.update(compute_metrics(data, float(s["h_d_m"]), _delta_s_max(case.sets), case.windows))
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
        ctx.say(f"[{i}/{len(cases)}] {c.name}: {row['status']}, max|err| {_fmt(row.get('max_abs_err_m'))} m, "
                f"min clearance {_fmt(row.get('min_clearance_m'))} m, "
                f"δs sat {_fmt(row.get('ds_sat_frac'))}, {row['wall_time_s']:.1f} s")
        out.append(r)
    return out


# ---------------------------------------------------------------------------
# tables
# ---------------------------------------------------------------------------
def _fmt(v, nd: int = 2) -> str:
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
        lines.append("| " + " | ".join(_fmt(r.get(k)) for k, _ in columns) + " |")
    return "\n".join(lines) + "\n"


_METRIC_COLS = [("max_abs_err_m", "max (m)"), ("max_above_m", "above (m)"), ("max_below_m", "below (m)"),
                ("rms_err_m", "RMS (m)"), ("min_clearance_m", "clr (m)"), ("collided", "contact"),
                ("ds_sat_frac", "δs sat"), ("ds_flips_per_s", "flips/s"),
                ("ds_mean_rate_deg_s", "mean abs dδs/dt (°/s)"), ("reached_goal", "goal")]


def _finish(ctx: StudyContext, name: str, results: Sequence[CaseResult], label_cols: Sequence[Tuple[str, str]],
            extra_md: str = "", metric_cols=None, figures: Sequence[Path] = ()) -> List[Dict[str, object]]:
    rows = [r.row for r in results]
    write_table(ctx.out / "metrics.csv", rows)
    md = f"# Study `{name}`\n\nCommand: `{_command(ctx)}`\n\n"
    md += markdown_table(rows, list(label_cols) + list(metric_cols or _METRIC_COLS)) + extra_md
    if figures:
        md += "\nFigures: " + ", ".join(f"`{Path(p).name}`" for p in figures) + "\n"
    atomic_write(ctx.out / "metrics.md", lambda f: f.write(md))
    write_json(ctx.out / "study.json", {
        "study": name, "command": _command(ctx), "fast": ctx.fast, "engine": ctx.engine,
        "ssp": str(ctx.ssp) if ctx.ssp else None, "created": datetime.now().isoformat(timespec="seconds"),
        "figures": [Path(p).name for p in figures], "rows": rows})
    if not ctx.quiet:
        print(md)
        print(f"study {name}: table {ctx.out / 'metrics.csv'}")
    return rows


def _command(ctx: StudyContext) -> str:
    return "tfcosim " + " ".join(shlex.quote(a) for a in ctx.argv) if ctx.argv else "tfcosim study"


# ---------------------------------------------------------------------------
# plots
# ---------------------------------------------------------------------------
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _along(data) -> np.ndarray:
    x, y = data["vehicle.x"], data["vehicle.y"]
    return np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])


def _seabed_of(summary):
    from components.seabed import load_seabed
    return load_seabed(str(summary.get("terrain", "table3")))


def plot_track_panels(path: Path, results: Sequence[CaseResult], title: str, xkey: str = "x",
                      h_d: float = 10.0, dpi: int = 80) -> Path:
    """Seabed, commanded and actual track; altitude error; pitch; delta_s —
    one column of four panels, one line per case (the paper's Figs 4-10)."""
    plt = _plt()
    fig, axs = plt.subplots(4, 1, figsize=(10, 9.5), sharex=True,
                            gridspec_kw={"height_ratios": [2.2, 1, 1, 1]})
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    tracks = [r.data["vehicle.x"] if xkey == "x" else _along(r.data) for r in results]
    # the seabed under the run that covers the longest stretch (the cases share
    # one line over one terrain; a short or failed run must not crop it)
    widest = max(range(len(results)), key=lambda i: float(np.ptp(tracks[i])) if len(tracks[i]) else -1.0)
    for i, r in enumerate(results):
        d = r.data
        s = tracks[i]
        z, alt = d["vehicle.z"], d["altitude_true"]
        c = colors[i % len(colors)]
        lab = r.case.name
        if i == widest:
            sea = -(z + alt)
            axs[0].fill_between(s, sea, sea.min() - 8, color="sienna", alpha=0.45, label="seabed")
            axs[0].plot(s, sea + h_d, color="k", ls="--", lw=0.7, label=f"seabed + h_d ({h_d:g} m)")
        if len(results) == 1:
            axs[0].step(s, -d["extractor.z_d"], where="post", color="tab:orange", lw=0.8,
                        label="commanded z_d")
        axs[0].plot(s, -z, color=c, lw=1.2, label=f"{lab} track" if len(results) > 1 else "actual track")
        axs[1].plot(s, alt - h_d, color=c, lw=0.9, label=lab)
        axs[2].plot(s, np.degrees(d["vehicle.theta"]), color=c, lw=0.9, label=lab)
        axs[3].plot(s, np.degrees(d["controller.delta_s"]), color=c, lw=0.6, alpha=0.8, label=lab)
    axs[0].set_ylabel("elevation −z (m)")
    axs[0].legend(fontsize=7, loc="lower left", ncol=2)
    axs[0].set_title(title, fontsize=10)
    axs[1].axhline(0, color="k", lw=0.5)
    post = [r.row.get("max_abs_err_m") for r in results if r.row.get("max_abs_err_m") is not None]
    lim = max(2.0, 1.2 * max(post)) if post else None
    if lim is not None:
        axs[1].set_ylim(-lim, lim)
    axs[1].set_ylabel("altitude error (m)\n(descent clipped)" if lim is not None else "altitude error (m)")
    axs[2].set_ylabel("pitch θ (deg)")
    axs[3].set_ylabel("δs (deg)")
    axs[3].set_xlabel("north x (m)" if xkey == "x" else "distance along track (m)")
    if len(results) > 1:
        axs[1].legend(fontsize=7, ncol=min(4, len(results)))
    for a in axs:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return Path(path)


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
            if r.row.get(f"{w}_max_abs_err_m") is not None:
                rows.append({"case": r.case.name, "part": w,
                             **{k: r.row.get(f"{w}_{k}") for k in
                                ("max_abs_err_m", "max_below_m", "min_clearance_m", "ds_sat_frac")}})
    if not rows:
        return ""
    return ("\nSteep parts of profile2d (vehicle x windows "
            + ", ".join(f"{k} {a:g}–{b:g} m" for k, (a, b) in PROFILE2D_WINDOWS.items()) + "):\n\n"
            + markdown_table(rows, [("case", "case"), ("part", "part"), ("max_abs_err_m", "max (m)"),
                                    ("max_below_m", "below (m)"), ("min_clearance_m", "clr (m)"),
                                    ("ds_sat_frac", "δs sat")]))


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
    cols = list(_METRIC_COLS) + [("ds_rms_deg", "δs RMS (°)")]
    return _finish(ctx, "angles", res, [("alpha1_deg", "α1 (°)"), ("alpha3_deg", "α3 (°)")],
                   metric_cols=cols, figures=figs, extra_md=_windows_md(res))


def plot_table3(ctx: StudyContext, r: CaseResult, dpi: int = 80) -> List[Path]:
    """3-D view, plan view, altitude error and pitch (paper Figs 11-13)."""
    plt = _plt()
    d = r.data
    x, y, z, t = d["vehicle.x"], d["vehicle.y"], d["vehicle.z"], d["time"]
    seabed = _seabed_of(r.summary)
    xs = np.linspace(-500, 500, 101)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    D = seabed.depth_array(X, Y)
    paths = []
    fig = plt.figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(Y, X, -D, cmap="terrain", alpha=0.55, linewidth=0, rstride=2, cstride=2)
    ax.plot(y, x, -z, "g-", lw=2, label="track (green)")
    ax.plot(y, x, np.full_like(z, -D.max() - 5), "r:", lw=1.2, label="horizontal projection (red)")
    ax.set_xlabel("east y (m)")
    ax.set_ylabel("north x (m)")
    ax.set_zlabel("elevation −z (m)")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(f"Table 3 mission, u = {r.case.labels.get('speed_mps', 2):g} m/s (cf. paper Fig 11)", fontsize=10)
    fig.tight_layout()
    paths.append(ctx.out / "table3_3d.png")
    fig.savefig(paths[-1], dpi=dpi)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    cs = ax.contourf(Y, X, -D, levels=20, cmap="terrain")
    fig.colorbar(cs, ax=ax, label="seabed elevation −depth (m)")
    ax.plot(y, x, "k-", lw=1.5, label="track")
    ax.plot([-400, 400], [-400, 400], "w--", lw=0.8, label="start–goal line")
    ax.plot(y[0], x[0], "go", label="start")
    ax.plot(400, 400, "r*", ms=10, label="goal")
    ax.set_aspect("equal")
    ax.set_xlabel("east y (m)")
    ax.set_ylabel("north x (m)")
    ax.set_title("plan view", fontsize=10)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    paths.append(ctx.out / "table3_plan.png")
    fig.savefig(paths[-1], dpi=dpi)
    plt.close(fig)

    h_d = float(r.summary["h_d_m"])
    fig, ax = plt.subplots(figsize=(9, 3.6))
    ax.plot(t, d["altitude_true"] - h_d, "r-", lw=1)
    ax.axhline(0, color="k", lw=0.5)
    if r.row.get("settle_time_s") is not None:
        ax.axvline(r.row["settle_time_s"], color="gray", ls=":", lw=0.8, label="settled")
    ax.set_ylim(max(-6.0, ax.get_ylim()[0]), min(6.0, ax.get_ylim()[1]))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("altitude − h_d (m)")
    ax.set_title(f"height error, h_d = {h_d:g} m: max after settling {_fmt(r.row.get('max_abs_err_m'))} m "
                 f"(paper Fig 12: 1.11 m); start at 40 m altitude clipped", fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(ctx.out / "table3_error.png")
    fig.savefig(paths[-1], dpi=dpi)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 3.6))
    ax.plot(t, np.degrees(d["vehicle.theta"]), "g-", lw=1, label="pitch θ")
    ax.plot(t, np.degrees(d["controller.theta_d"]), "k:", lw=0.8, label="θ_d (α1, saturated)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("deg")
    ax.set_title("pitch response (cf. paper Fig 13)", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(ctx.out / "table3_pitch.png")
    fig.savefig(paths[-1], dpi=dpi)
    plt.close(fig)
    return paths


def study_table3(ctx: StudyContext) -> List[Dict[str, object]]:
    cases = [Case(f"u{u:g}", {"terrain": "table3", "speed_mps": float(u)}, scenario="table3",
                  parameter_sets=[f"speed{u}"], stop_time=FAST_STOP_TIME if ctx.fast else None)
             for u in (2, 1, 3)]
    res = run_cases(cases, ctx)
    figs = plot_table3(ctx, res[0])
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
    cols = [("max_abs_err_m", "max (m)"), ("max_below_m", "below (m)"), ("rms_err_m", "RMS (m)"),
            ("min_clearance_m", "clr (m)"), ("collided", "contact"), ("contact_events", "contacts"),
            ("lock_loss_events", "lock losses"), ("ds_sat_frac", "δs sat"), ("reached_goal", "goal")]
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
        f = r.row.get("ds_flips_per_s")
        r.row["ds_flips_per_tick"] = None if f is None else f / r.case.labels["control_hz"]
    figs = [_plot_rates(ctx, res, terrain) for terrain in ("table3", "profile2d")]
    figs.append(_plot_rates_deltas(ctx, res))
    cols = [("max_abs_err_m", "max (m)"), ("max_below_m", "below (m)"), ("rms_err_m", "RMS (m)"),
            ("min_clearance_m", "clr (m)"), ("collided", "contact"), ("ds_sat_frac", "δs sat"),
            ("ds_flips_per_s", "flips/s"), ("ds_flips_per_tick", "flips/tick"),
            ("pitch_rms_deg", "θ RMS (°)"), ("reached_goal", "goal")]
    gain_md = ("\nGains: paper = c1 1.5, c2 5, c3 2.5, p2 3; mission = the SSP defaults "
               "(c1 0.2, c2 3.5, c3 1, p2 20, tau_zd 1 s); 2hz = mission with c2 2, c3 1, p2 10. "
               "Sonar and extractor at 2 Hz in every case.\n")
    return _finish(ctx, "rates", res, [("terrain", "terrain"), ("gains", "gains"), ("control_hz", "ctl (Hz)")],
                   metric_cols=cols, figures=figs, extra_md=gain_md)


def _plot_rates(ctx, res, terrain, dpi=80) -> Path:
    plt = _plt()
    fig, axs = plt.subplots(1, 4, figsize=(13, 3.6))
    for gname in ("paper", "mission", "2hz"):
        rr = sorted((r for r in res if r.case.labels["terrain"] == terrain and r.case.labels["gains"] == gname),
                    key=lambda r: r.case.labels["control_hz"])
        if not rr:
            continue
        hz = [r.case.labels["control_hz"] for r in rr]
        for ax, key, lab in zip(axs, ("max_abs_err_m", "min_clearance_m", "ds_sat_frac", "ds_flips_per_s"),
                                ("max |error| (m)", "min clearance (m)", "δs saturated fraction",
                                 "δs sign flips per s")):
            ax.plot(hz, [np.nan if r.row.get(key) is None else r.row[key] for r in rr], "o-", label=gname)
            ax.set_xscale("log")
            ax.set_xticks(hz)
            ax.set_xticklabels([f"{h:g}" for h in hz])
            ax.set_xlabel("controller rate (Hz)")
            ax.set_title(lab, fontsize=9)
            ax.grid(alpha=0.3)
    axs[0].legend(fontsize=8)
    fig.suptitle(f"{terrain}, u = 2 m/s, sonar 2 Hz", fontsize=10)
    fig.tight_layout()
    p = ctx.out / f"rates_{terrain}.png"
    fig.savefig(p, dpi=dpi)
    plt.close(fig)
    return p


def _plot_rates_deltas(ctx, res, dpi=80) -> Path:
    """delta_s over 40 s of Table 3 with the 2 Hz controller, per gain set."""
    plt = _plt()
    sel = [r for r in res if r.case.labels["terrain"] == "table3" and r.case.labels["control_hz"] == 2]
    fig, axs = plt.subplots(len(sel), 1, figsize=(10, 1.9 * len(sel) + 0.6), sharex=True, squeeze=False)
    for ax, r in zip(axs[:, 0], sel):
        t = r.data["time"]
        t0 = min(200.0, max(0.0, float(t[-1]) - 40.0))
        m = (t >= t0) & (t <= t0 + 40.0)
        ax.plot(t[m], np.degrees(r.data["controller.delta_s"][m]), "m-", lw=0.9, label="δs")
        ax.plot(t[m], np.degrees(r.data["vehicle.theta"][m]), "g-", lw=0.9, label="θ")
        ax.set_ylabel("deg")
        ax.set_title(f"gains {r.case.labels['gains']}: δs saturated {_fmt(r.row.get('ds_sat_frac'))}, "
                     f"{_fmt(r.row.get('ds_flips_per_tick'))} sign flips per controller tick", fontsize=9)
        ax.grid(alpha=0.3)
    axs[0, 0].legend(fontsize=8, loc="upper right")
    axs[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    p = ctx.out / "rates_2hz_delta_s.png"
    fig.savefig(p, dpi=dpi)
    plt.close(fig)
    return p


def study_montecarlo(ctx: StudyContext):
    from .montecarlo import run_montecarlo_study
    return run_montecarlo_study(ctx)


_RUNNERS: Dict[str, Callable[[StudyContext], object]] = {
    "speeds": study_speeds, "angles": study_angles, "table3": study_table3,
    "baseline": study_baseline, "rates": study_rates, "montecarlo": study_montecarlo,
}


def run_study(name: str, ctx: StudyContext):
    if name not in _RUNNERS:
        raise StudyError(f"study {name!r}: choose one of {', '.join(STUDIES)}")
    from .run import ENGINES
    if ctx.engine not in ENGINES:
        raise StudyError(f"--engine {ctx.engine!r}: choose one of {', '.join(ENGINES)}")
    if name != "montecarlo":          # the Monte Carlo validates its plan first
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
    mc.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (default 2)")
    mc.add_argument("--retry-failed", action="store_true", help="rerun runs recorded as failed")
    mc.add_argument("--no-baseline", action="store_true",
                    help="skip the single-altimeter baseline on the same seeds")


def _default_out(name: str) -> Path:
    return new_run_dir(f"study-{name}")


def _argv_from_args(args) -> List[str]:
    """The command line of this study, rebuilt from the parsed arguments."""
    out = ["study", args.name]
    if args.out:
        out += ["--out", str(args.out)]
    for flag in ("fast", "quiet", "retry_failed", "no_baseline"):
        if getattr(args, flag, False):
            out.append("--" + flag.replace("_", "-"))
    if args.engine != "fmpy":
        out += ["--engine", args.engine]
    for name in getattr(args, "parameter_set", None) or ():
        out += ["--parameter-set", name]
    if args.ssp:
        out += ["--ssp", str(args.ssp)]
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
    from .run import ensure_built, default_ssp_path
    ssp = Path(args.ssp) if getattr(args, "ssp", None) else None
    ensure_built(ssp or default_ssp_path())
    argv = _argv_from_args(args)
    ctx = StudyContext(out=Path(args.out) if args.out else _default_out(args.name), fast=args.fast,
                       engine=args.engine, ssp=ssp, quiet=args.quiet, argv=list(argv),
                       runs=args.runs, seed=args.seed, scheduler=args.scheduler, workers=args.workers,
                       retry_failed=args.retry_failed, baseline=not args.no_baseline,
                       parameter_sets=tuple(getattr(args, "parameter_set", None) or ()))
    if args.name != "montecarlo" and (args.runs is not None or args.scheduler):
        raise StudyError("--runs and --scheduler apply to the montecarlo study only")
    if args.name == "montecarlo" and ctx.parameter_sets:
        raise StudyError("--parameter-set does not apply to the montecarlo study (it flies the mission's "
                         "default method for both systems)")
    t0 = _time.perf_counter()
    result = run_study(args.name, ctx)
    wall = _time.perf_counter() - t0
    if args.name == "montecarlo":
        failed = result.get("failed_runs", 0)
        ctx.say(f"study montecarlo: {ctx.out} ({wall:.0f} s); {failed} failed run(s)")
        return 3 if failed else 0
    failed = [r["case"] for r in result if r.get("status") not in ("ok",)]
    ctx.say(f"study {args.name}: {ctx.out} ({wall:.0f} s)")
    if failed:
        print(f"tfcosim study {args.name}: run(s) not ok: {', '.join(failed)}", file=sys.stderr)
        return 3
    return 0
