"""One run of the terrain-following system: scenario -> engine -> result files.

This layer knows our system (component names, the terrain parameter, the
mission geometry); :mod:`tfcosim.master` does not. ``run_mission`` is what
``tfcosim run`` calls; studies call it too.
"""
from __future__ import annotations

import math
import os
import shutil
import sys
import tempfile
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from components.vehicle import VehicleParams

from .master import COUPLINGS, Master, RunOutcome
from .results import make_out_dir, new_run_dir, write_csv, write_json

__all__ = ["RunConfig", "RunResult", "run_mission", "parse_set", "ENGINES", "SCENARIOS",
           "default_ssp_path", "ensure_built", "RunError", "SetupError"]

ENGINES = ("fmpy", "reference", "libcosim", "ecos")
#: scenario name -> parameter set (SSV) inside the SSP; None = the archive's own bindings
SCENARIOS = {"table3": None, "profile2d": "profile2d", "baseline": "baseline_altimeter",
             "baseline-profile2d": ["profile2d", "baseline_altimeter"]}
BASE_STEP = 0.02
#: altitude (m) of a start given by --start/--terrain (Table 3 starts at 40 m;
#: in water shallower than 80 m the vehicle starts at half the depth)
START_ALTITUDE_M = 40.0
#: Default stop time = margin x straight-line distance / speed: the track over
#: the seabed is longer than the straight line (pitching: horizontal speed is
#: u cos(theta)); the run ends earlier when the goal is reached.
STOP_TIME_MARGIN = 1.10


class RunError(ValueError):
    """Bad run configuration (one line, names the option and the value)."""


class SetupError(RunError):
    """An FMU rejected the system before the first step (instantiation,
    parameters, initialisation): bad input, nothing was simulated. The message
    is the master's one line with the FMU's own log message, e.g.
    ``vehicle: fmi2ExitInitializationMode returned fatal at t=0 s: parameter
    m=0.0 is invalid: must be > 0``."""


def _build_sources() -> List[Path]:
    """Every file that goes into the FMUs and the SSP (see :func:`build_key`)."""
    from . import ssp as sspmod
    here = Path(__file__).resolve().parent
    files = []
    # the sibling packages of this one (a checkout and an installed tree alike), not
    # whatever ``import components`` finds now: a third-party FMU run in this process
    # may have put its own bundled ``components`` package in the module cache
    for pkg in (here.parent / "components", here.parent / "fmus"):
        files += sorted(p for p in pkg.rglob("*") if p.is_file() and p.suffix in (".py", ".asc", ".nc", ".bag")
                        and "__pycache__" not in p.parts)
    src = Path(sspmod.SOURCE_DIR)
    files += sorted(p for p in src.rglob("*") if p.is_file() and p.suffix in (".ssd", ".ssv", ".py")
                    and "__pycache__" not in p.parts)
    files += [here / n for n in ("build.py", "modeldesc.py", "archive.py", "launcher.py") if (here / n).is_file()]
    files += sorted((here / "ssp").glob("*.py"))
    files += sorted(p for p in here.rglob("*") if p.suffix in (".c", ".h") and p.is_file())
    return files


def build_key() -> str:
    """Hash of the build inputs: the sources of :func:`_build_sources` (names
    and contents), the pythonfmu version, the Python version and interpreter. A changed
    source gives a new key, hence a fresh build."""
    import hashlib
    import platform
    h = hashlib.sha256()
    try:
        from importlib.metadata import version
        h.update(f"pythonfmu {version('pythonfmu')}\n".encode())
    except Exception:  # noqa: BLE001
        pass
    # the interpreter too: an FMU built here names it for non-Python hosts
    h.update(f"python {platform.python_version()} {sys.executable}\n".encode())
    for p in _build_sources():
        h.update(p.name.encode() + b"\0")
        try:
            h.update(p.read_bytes())
        except OSError:
            h.update(b"<missing>")
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """Per-user build cache: ``$TFCOSIM_CACHE``, else ``$XDG_CACHE_HOME/tfcosim``,
    else ``~/.cache/tfcosim``."""
    env = os.environ.get("TFCOSIM_CACHE")
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "tfcosim"


def default_ssp_path() -> Path:
    """The SSP ``tfcosim run`` uses without ``--ssp``: in the per-user cache,
    in a folder named by :func:`build_key` (the same wherever the command
    runs; rebuilt when a source changed)."""
    return cache_dir() / f"build-{build_key()}" / "terrain_following.ssp"


def ensure_built(ssp_path: Path, quiet: bool = True) -> Path:
    """Build the FMUs and the SSP if ``ssp_path`` is the default and missing."""
    if ssp_path.exists():
        return ssp_path
    if ssp_path.resolve() != default_ssp_path().resolve():
        raise RunError(f"--ssp {ssp_path}: no such file")
    from .build import build_all
    if not quiet:
        print(f"building the FMUs and the SSP into {ssp_path.parent} (sources changed or first run)",
              file=sys.stderr)
    try:
        build_all(ssp_path.parent, quiet=True)
    except OSError as e:
        raise RunError(f"cannot build into {ssp_path.parent} ({e.strerror or e}); "
                       "set TFCOSIM_CACHE to a writable folder") from None
    return ssp_path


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
    #: a grid file or a terrain name (sets ``sounders.terrain``); None: the SSP's
    terrain: Optional[str] = None
    #: start / goal (x north, y east) in metres, "X,Y" or a pair; None: the
    #: scenario's, or the grid's diagonal from 10 % to 90 % for a grid file
    start: Optional[object] = None
    goal: Optional[object] = None
    #: replace the results of an earlier run in ``out_dir`` (else a non-empty folder is refused)
    overwrite: bool = False
    #: result columns kept in memory for the caller (None: all); results.csv always has all
    keep_columns: Optional[Sequence[str]] = None
    #: called with the simulated time (s) after every checked chunk of rows (fmpy engine:
    #: every 5 s of simulated time): progress displays, and tests that act at a simulated time
    on_progress: Optional[object] = None


@dataclass
class RunResult:
    out_dir: Path
    summary: Dict
    outcome: RunOutcome

    @property
    def ok(self) -> bool:
        return self.outcome.status == "ok"


def _rate_to_step(rate, option):
    if rate is None:
        return None
    try:
        rate = float(rate)
    except (TypeError, ValueError):
        raise RunError(f"{option} {rate!r}: not a number") from None
    if not (math.isfinite(rate) and rate > 0):
        raise RunError(f"{option} {rate!r}: must be a positive rate in Hz")
    step = 1.0 / rate
    ratio = step / BASE_STEP
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise RunError(f"{option} {rate:g} Hz: its step {step:g} s is not an integer multiple of "
                       f"the {BASE_STEP:g} s base step (50 Hz / integer)")
    return round(ratio) * BASE_STEP


def _overrides(cfg: RunConfig) -> Dict[Tuple[str, str], object]:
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
    if cfg.terrain is not None:
        t = str(cfg.terrain).strip()
        if not t:
            raise RunError("--terrain '': give a built-in name, random<n>:<seed> or a .asc/.nc/.bag file")
        base = t.rsplit("#", 1)[0]
        if _is_file_spec(t) and Path(base).expanduser().is_file():
            t = str(Path(base).expanduser().resolve()) + t[len(base):]   # the FMU may run elsewhere
        ov[("sounders", "terrain")] = t
    ov.update(cfg.sets)
    return ov


def _stop_time(cfg: RunConfig, params: Mapping[Tuple[str, str], object], desc_stop: Optional[float]) -> float:
    if cfg.stop_time is not None:
        st = cfg.stop_time
        if not (isinstance(st, (int, float)) and math.isfinite(st) and st > 0):
            raise RunError(f"--stop-time {st!r}: must be a positive number of seconds")
        if st < BASE_STEP:
            raise RunError(f"--stop-time {st!r}: shorter than one base step ({BASE_STEP:g} s)")
        return round(st / BASE_STEP) * BASE_STEP
    try:
        dist = math.hypot(float(params[("controller", "x_goal")]) - float(params[("vehicle", "x0")]),
                          float(params[("controller", "y_goal")]) - float(params[("vehicle", "y0")]))
        u = float(params[("controller", "u_ref")])
        return math.ceil(STOP_TIME_MARGIN * dist / u / BASE_STEP) * BASE_STEP
    except (KeyError, ValueError, ZeroDivisionError):
        if desc_stop:
            return desc_stop
        raise RunError("no stop time: give --stop-time") from None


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


#: result files a run writes into its folder (removed by ``--overwrite``)
RUN_FILES = ("results.csv", "summary.json", "track.png", "profile.png", "timeseries.png",
             "engine.json", "OspSystemStructure.xml")


def _check_out(path: Path, overwrite: bool) -> None:
    """Refuse an output folder that would mix or lose results (nothing is created)."""
    if path.exists() and not path.is_dir():
        raise RunError(f"--out {path}: is a file, not a folder")
    if path.is_dir():
        entries = sorted(p.name for p in path.iterdir())
        if entries and not overwrite:
            raise RunError(f"--out {path}: folder exists and is not empty ({len(entries)} entries, "
                           f"e.g. {entries[0]}); give --overwrite to replace its results, or another folder")
        if not os.access(path, os.W_OK | os.X_OK):
            raise RunError(f"--out {path}: folder is not writable")


def _clear_old_results(path: Path) -> None:
    """``--overwrite``: remove the files an earlier run wrote (nothing else)."""
    for p in path.iterdir():
        if p.name in RUN_FILES or (p.name.startswith(".") and p.name.endswith(".tmp")
                                  and p.name.split(".")[1] in RUN_FILES[:2]):
            try:
                p.unlink()
            except OSError as e:
                raise RunError(f"--out {path}: cannot remove the old {p.name} ({e.strerror or e})") from None


class Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGHUP outside the simulation loop (SIGINT stays KeyboardInterrupt)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


class _signals:
    """Within the block: SIGTERM and SIGHUP raise :class:`Interrupted`
    (like Ctrl-C's KeyboardInterrupt); ``hold=True`` instead holds SIGINT,
    SIGTERM and SIGHUP and raises once the block is complete (result files
    written whole). Main thread only; elsewhere a no-op."""

    def __init__(self, hold: bool = False):
        self.hold = hold

    def __enter__(self):
        import signal
        import threading
        self._got, self._prev = None, {}
        if threading.current_thread() is threading.main_thread():
            names = ("SIGINT", "SIGTERM", "SIGHUP") if self.hold else ("SIGTERM", "SIGHUP")
            for n in names:
                sig = getattr(signal, n, None)
                if sig is not None and signal.getsignal(sig) is not signal.SIG_IGN:
                    self._prev[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        import signal
        if self.hold:
            self._got = self._got or signum
            return
        raise KeyboardInterrupt if signum == signal.SIGINT else Interrupted(signum)

    def __exit__(self, *exc):
        import signal
        for sig, prev in self._prev.items():
            signal.signal(sig, prev)
        if self._got and exc[0] is None:
            raise KeyboardInterrupt if self._got == signal.SIGINT else Interrupted(self._got)
        return False


def signal_exit_code(signum: Optional[int]) -> int:
    """128 + the signal number: 130 SIGINT, 143 SIGTERM, 129 SIGHUP."""
    return 128 + int(signum or 2)


def _interrupt_reason(signum: Optional[int], where: str) -> str:
    import signal
    who = "the user" if signum in (None, signal.SIGINT) else signal.Signals(signum).name
    return f"interrupted by {who} {where}"


def run_mission(cfg: RunConfig, out_dir: Optional[Path] = None) -> RunResult:
    """Run one mission and write ``results.csv``, ``summary.json`` and plots.

    Raises :class:`RunError`, :class:`~tfcosim.master.MasterError` or
    :class:`~tfcosim.ssp.SspError` for bad input before anything runs; a
    failure during the run is reported in the result (status != "ok") with
    the partial results written. Status ``collided`` when the vehicle
    touched the seabed (clearance below the hull radius): by default the
    run ends there; ``cfg.stop_on_contact=False`` keeps flying, the status
    is ``collided`` all the same. SIGTERM and SIGHUP are handled as Ctrl-C:
    status ``interrupted``, partial results kept.
    """
    with _signals():
        return _run_mission(cfg, out_dir)


def _terrain_geometry(cfg: RunConfig, seabed, params, from_file: bool):
    """Start, goal and the parameters they set (``--start``/``--goal``/``--terrain``)."""
    start = parse_xy(cfg.start, "--start") if cfg.start is not None else None
    goal = parse_xy(cfg.goal, "--goal") if cfg.goal is not None else None
    bounds = getattr(seabed, "bounds", None)
    if from_file and bounds is not None:
        x0, x1, y0, y1 = bounds
        if start is None:
            start = (x0 + 0.1 * (x1 - x0), y0 + 0.1 * (y1 - y0))
        if goal is None:
            goal = (x0 + 0.9 * (x1 - x0), y0 + 0.9 * (y1 - y0))
    if start is None and goal is None and cfg.terrain is None:
        return {}
    if start is None:
        start = (float(params[("vehicle", "x0")]), float(params[("vehicle", "y0")]))
    if goal is None:
        goal = (float(params[("controller", "x_goal")]), float(params[("controller", "y_goal")]))
    if bounds is not None and all(math.isfinite(b) for b in bounds):
        x0, x1, y0, y1 = bounds
        for opt, (px, py) in (("--start", start), ("--goal", goal)):
            if not (x0 <= px <= x1 and y0 <= py <= y1):
                raise RunError(f"{opt} {px:g},{py:g}: outside the terrain grid (x north {x0:g} .. {x1:g} m, "
                               f"y east {y0:g} .. {y1:g} m)")
    if math.hypot(goal[0] - start[0], goal[1] - start[1]) < 2 * _goal_tolerance():
        raise RunError(f"--goal {goal[0]:g},{goal[1]:g}: less than {2 * _goal_tolerance():g} m from the start "
                       f"{start[0]:g},{start[1]:g}; nothing to fly")
    depth = float(seabed.depth(*start))
    if not depth > 0:
        raise RunError(f"--start {start[0]:g},{start[1]:g}: the seabed there is {-depth:g} m above the sea surface")
    z0 = max(depth - START_ALTITUDE_M, 0.5 * depth)
    return {("vehicle", "x0"): start[0], ("vehicle", "y0"): start[1], ("vehicle", "z0"): z0,
            ("vehicle", "psi0"): math.atan2(goal[1] - start[1], goal[0] - start[0]),
            ("controller", "x_goal"): goal[0], ("controller", "y_goal"): goal[1]}


def _goal_tolerance() -> float:
    from .evaluate import GOAL_TOLERANCE_M
    return GOAL_TOLERANCE_M


class _Sink:
    """Streams rows to ``results.csv`` (all columns plus ``altitude_true``)
    and keeps ``keep`` columns (None: all) in memory for the evaluation."""

    def __init__(self, out_dir: Path, seabed, keep: Optional[Sequence[str]]):
        self.out_dir, self.seabed, self.keep = out_dir, seabed, keep
        self.stream = None
        self.columns: List[str] = []
        self._perm = None
        self._merged = 0      # self._time[:_merged] (and every column's) are merged pieces
        self._time: List[np.ndarray] = []
        self._cols: Dict[str, List[np.ndarray]] = {}

    def open(self, columns: Sequence[str]) -> None:
        from .results import CsvStream
        self.columns = list(columns) + ["altitude_true"]
        try:
            self.stream = CsvStream(self.out_dir / "results.csv", self.columns)
        except OSError as e:
            raise RunError(f"--out {self.out_dir}: cannot write there ({e.strerror or e})") from None
        kept = self.columns if self.keep is None else [c for c in self.columns if c in set(self.keep)]
        self._cols = {c: [] for c in kept}

    def __call__(self, time, block, rec_columns, canonical=None):
        if self._perm is None:
            if self.stream is None:
                self.open(canonical or rec_columns)
            pos = {c: i for i, c in enumerate(rec_columns)}
            self._perm = np.array([pos[c] for c in self.columns[:-1]], np.intp)
        mat = block[:, self._perm]
        ix = {c: i for i, c in enumerate(self.columns[:-1])}
        alt = _altitude(self.seabed, mat[:, ix["vehicle.x"]], mat[:, ix["vehicle.y"]], mat[:, ix["vehicle.z"]]) \
            if "vehicle.x" in ix else np.full(len(time), np.nan)
        self.stream.write(time, np.column_stack([mat, alt]))
        self._time.append(np.array(time, float))
        for c, parts in self._cols.items():
            parts.append(alt.copy() if c == "altitude_true" else mat[:, ix[c]].copy())
        if len(self._time) - self._merged >= self.CONSOLIDATE:   # few large arrays, not many small ones
            m = self._merged
            self._time[m:] = [np.concatenate(self._time[m:])]
            for parts in self._cols.values():
                parts[m:] = [np.concatenate(parts[m:])]
            self._merged = m + 1

    #: pieces between merges of the kept rows (64 chunks = 320 s of simulated time)
    CONSOLIDATE = 64

    def result(self):
        """(time, data) of every row, the kept columns; frees the chunk lists."""
        time = np.concatenate(self._time) if self._time else np.zeros(0)
        self._time = []
        data = {}
        for c in list(self._cols):
            parts = self._cols.pop(c)
            data[c] = np.concatenate(parts) if parts else np.zeros(0)
        return time, data


def _run_mission(cfg: RunConfig, out_dir: Optional[Path]) -> RunResult:
    from . import ssp as sspmod
    from components.seabed import load_seabed
    from .evaluate import summarize_columns, HULL_RADIUS_M, GOAL_TOLERANCE_M
    from .plots.worker import start_worker

    if cfg.engine not in ENGINES:
        raise RunError(f"--engine {cfg.engine!r}: choose one of {', '.join(ENGINES)}")
    if cfg.coupling not in COUPLINGS:
        raise RunError(f"--coupling {cfg.coupling!r}: choose one of {', '.join(COUPLINGS)}")
    if cfg.scenario not in SCENARIOS:
        raise RunError(f"--scenario {cfg.scenario!r}: choose one of {', '.join(SCENARIOS)}")
    out_dir = Path(out_dir) if out_dir else new_run_dir()
    _check_out(out_dir, cfg.overwrite)
    if cfg.start is not None:
        parse_xy(cfg.start, "--start")
    if cfg.goal is not None:
        parse_xy(cfg.goal, "--goal")
    ssp_path = Path(cfg.ssp) if cfg.ssp else default_ssp_path()
    ssp_path = ensure_built(ssp_path, quiet=not cfg.progress)
    psets = SCENARIOS[cfg.scenario]
    psets = [] if psets is None else ([psets] if isinstance(psets, str) else list(psets))
    psets += list(cfg.parameter_sets)
    tmp = Path(tempfile.mkdtemp(prefix="tfcosim_ssp_"))
    stream_sink = None
    plotter = start_worker() if cfg.plots else None   # imports matplotlib while the mission runs
    try:
        desc = sspmod.read_ssp(ssp_path, psets or None, extract_dir=tmp)
        overrides = _overrides(cfg)
        names = {c.name for c in desc.components}
        for (comp, var) in overrides:
            if comp not in names:
                raise RunError(f"--set {comp}.{var}: unknown component {comp!r} "
                               f"(components: {', '.join(sorted(names))})")
        steps = {}
        cs = _rate_to_step(cfg.control_rate, "--control-rate")
        ss = _rate_to_step(cfg.sonar_rate, "--sonar-rate")
        if cs is not None:
            steps["controller"] = cs
        if ss is not None:
            steps["sounders"] = ss
            steps["extractor"] = ss
        params = dict(desc.parameters)
        params.update(overrides)

        terrain = str(params.get(("sounders", "terrain"), "table3"))
        sounder_res = tmp / "_sounder_resources"
        try:
            seabed = load_seabed(terrain, search_dirs=_fmu_resource_dirs(desc, "sounders", sounder_res))
        except ValueError as e:   # SeabedError: name the FMU's resources, not our temporary copy
            msg = str(e).replace(str(sounder_res / "resources"), "<SounderArray.fmu>/resources")
            raise RunError(f"--terrain {msg}" if cfg.terrain is not None and not msg.startswith("terrain")
                           else msg) from None
        geometry = _terrain_geometry(cfg, seabed, params, from_file=cfg.terrain is not None and _is_file_spec(terrain))
        for k, v in geometry.items():
            if k not in cfg.sets:          # an explicit --set wins
                overrides[k] = v
                params[k] = v
        stop = _stop_time(cfg, params, desc.stop_time)
        h_d = float(params.get(("extractor", "h_d"), 10.0))
        goal = (float(params.get(("controller", "x_goal"), 400.0)),
                float(params.get(("controller", "y_goal"), 400.0)))

        bar = None
        if cfg.progress and cfg.engine in ("libcosim", "ecos"):   # the fmpy master shows its own
            try:
                from tqdm import tqdm
                bar = tqdm(total=round(stop / BASE_STEP), unit="step", delay=2.0, leave=False,
                           desc=f"co-simulation ({cfg.engine})", mininterval=0.5)
            except ImportError:  # pragma: no cover
                bar = None

        def monitor(time, data, k0, k1):
            if cfg.on_progress is not None:
                cfg.on_progress(float(time[k1]))
            if bar is not None:
                bar.update(round(float(time[k1]) / BASE_STEP) - bar.n)
            x, y = data["vehicle.x"][k0:k1 + 1], data["vehicle.y"][k0:k1 + 1]
            c_row = g_row = None
            if cfg.stop_on_contact:
                alt = _altitude(seabed, x, y, data["vehicle.z"][k0:k1 + 1])
                bad = np.flatnonzero(alt < HULL_RADIUS_M)
                if bad.size:
                    c_row = (k0 + int(bad[0]), float(alt[bad[0]]))
            near = np.flatnonzero(np.hypot(x - goal[0], y - goal[1]) < GOAL_TOLERANCE_M)
            if near.size:
                g_row = k0 + int(near[0])
            if c_row is not None and (g_row is None or c_row[0] <= g_row):
                row, a = c_row
                return row, f"seabed contact at t={time[row]:g} s (altitude {a:.2f} m)", "collided"
            if g_row is not None:
                return g_row, f"goal reached at t={time[g_row]:g} s", "ok"
            return None

        created = make_out_dir(out_dir, RunError)
        if cfg.overwrite:
            _clear_old_results(out_dir)
        keep = None if cfg.keep_columns is None else list(cfg.keep_columns) + list(_EVAL_COLUMNS)
        stream_sink = _Sink(out_dir, seabed, keep)
        if cfg.engine != "fmpy":
            try:   # an unwritable folder is found before anything runs
                probe = tempfile.NamedTemporaryFile(dir=out_dir, prefix=".write-test.")
                probe.close()
            except OSError as e:
                _remove_if_empty(created)
                raise RunError(f"--out {out_dir}: cannot write there ({e.strerror or e})") from None
        wall0 = _time.perf_counter()
        try:
            outcome = _run_engine(cfg, desc, overrides, steps, stop, monitor, out_dir, stream_sink)
        except BaseException:
            if stream_sink.stream is not None:
                stream_sink.stream.discard()
            _remove_if_empty(created)
            raise
        finally:
            if bar is not None:
                bar.total = bar.n        # ended early (goal, contact): the bar ends at 100 %
                bar.refresh()
                bar.close()
        wall = _time.perf_counter() - wall0
        if cfg.engine != "fmpy" and len(outcome.time):
            stream_sink(outcome.time, np.column_stack([outcome.data[c] for c in outcome.columns]),
                        list(outcome.columns), outcome.columns)
        if outcome.status == "failed" and (stream_sink.stream is None or not stream_sink.stream.rows):
            # rejected before the first step (an FMU refused a parameter or
            # its initial inputs): bad input, nothing to write
            if stream_sink.stream is not None:
                stream_sink.stream.discard()
            _remove_if_empty(created)
            raise SetupError(outcome.reason)
        if stream_sink.stream is None:      # interrupted before the first row
            stream_sink.open(outcome.columns)
        cols = list(stream_sink.columns)
        time_, data = stream_sink.result()
        outcome.time, outcome.data = time_, data
        # the metrics (NaN altitude rows, outside a gridded terrain, are left out and counted)
        summ = summarize_columns(time_, data, h_d, goal, float(params.get(("vehicle", "delta_s_max"),
                                                                          VehicleParams.delta_s_max)))
        status, reason = outcome.status, outcome.reason
        if summ.get("collided") and status in ("ok", "stopped"):   # a contact is never a success
            k = int(np.argmax(data["altitude_true"] < HULL_RADIUS_M))
            reason = (f"seabed contact at t={time_[k]:g} s (altitude {data['altitude_true'][k]:.2f} m); "
                      f"kept flying: {summ['contact_events']} contact(s), min clearance "
                      f"{summ['min_clearance_m']:.2f} m")
            status = "collided"
        outcome.status, outcome.reason = status, reason
        summ.update({
            "status": status, "reason": reason, "t_end_s": outcome.t_end,
            "wall_time_s": wall, "engine": cfg.engine, "coupling": cfg.coupling,
            "scenario": cfg.scenario, "parameter_sets": psets, "terrain": terrain,
            "start_xy_m": [float(params.get(("vehicle", "x0"), math.nan)),
                           float(params.get(("vehicle", "y0"), math.nan))],
            "goal_xy_m": list(goal), "stop_on_contact": cfg.stop_on_contact,
            "h_d_m": h_d, "stop_time_s": stop,
            "real_time_factor": (outcome.t_end / wall) if wall > 0 else None,
            "steps_s": {c.name: (steps.get(c.name) or c.step_size or desc.base_step or BASE_STEP)
                        for c in desc.components},
            "overrides": {f"{c}.{v}": (val if isinstance(val, (int, float, bool)) else str(val))
                          for (c, v), val in overrides.items()},
            "ssp": str(ssp_path),
            "signal": outcome.signum,
            "speed_mps": _float_or_none(params.get(("controller", "u_ref"))),
            "build": _build_info(ssp_path),
        })
        origin = getattr(seabed, "geographic_origin", None)
        if origin is not None:
            summ["terrain_frame"] = {"origin_lat_lon_deg": list(origin),
                                     "projection": "local equirectangular on WGS 84 about the grid centre "
                                                   "(x north, y east, m)"}
        info = getattr(outcome, "engine_info", None)
        if info:   # external engines: their own transfer rule and rates, not our --coupling
            summ["engine_info"] = info
            summ["coupling"] = info.get("rule", info.get("coupling", f"{cfg.engine} fixed-step"))
        summ["plots"] = "pending" if (cfg.plots and len(time_) > 2) else "none"
        def interrupted(e, where):
            """A signal after the simulation: the results are complete; record it.
            The run's own status stays when it is not ok (collided, failed)."""
            signum = getattr(e, "signum", None) or 2
            summ["plots"] = "interrupted" if summ["plots"] == "pending" else summ["plots"]
            summ["signal"] = outcome.signum = signum
            note = _interrupt_reason(signum, f"{where} (results complete)")
            if outcome.status == "ok":
                summ["status"] = outcome.status = "interrupted"
                outcome.reason = summ["reason"] = note
            else:
                outcome.reason = summ["reason"] = f"{outcome.reason}; {note}"
            summ["interrupted_after_run"] = True

        try:
            with _signals(hold=True):   # a signal now waits until both files are complete
                stream_sink.stream.commit()
                stream_sink = None
                write_json(out_dir / "summary.json", summ)
        except KeyboardInterrupt as e:   # held during the writes, raised after them
            interrupted(e, "while the results were written")
            with _signals(hold=True):
                write_json(out_dir / "summary.json", summ)
            return RunResult(out_dir, summ, outcome)
        if summ["plots"] == "pending":
            from .plots import plot_run   # looked up here: tests wrap it
            try:
                with _signals():
                    t0 = _time.perf_counter()
                    plot_run(out_dir, time_, data, seabed, h_d, summ, worker=plotter)
                    summ["plot_time_s"] = _time.perf_counter() - t0
                summ["plots"] = "written"
            except KeyboardInterrupt as e:   # Ctrl-C, SIGTERM, SIGHUP while plotting: results are complete
                interrupted(e, "while plotting")
            except Exception as e:  # noqa: BLE001 - a plot must never lose a result
                summ["plots"] = "failed"
                summ["plot_error"] = str(e)
            with _signals(hold=True):
                write_json(out_dir / "summary.json", summ)
        return RunResult(out_dir, summ, outcome)
    finally:
        if plotter is not None:
            plotter.close()
        if stream_sink is not None and stream_sink.stream is not None and not stream_sink.stream.closed:
            stream_sink.stream.discard()
        shutil.rmtree(tmp, ignore_errors=True)


#: columns the evaluation, the summary and the plots read (kept in memory
#: when ``RunConfig.keep_columns`` restricts the rest)
_EVAL_COLUMNS = ("vehicle.x", "vehicle.y", "vehicle.z", "vehicle.theta", "extractor.z_d", "extractor.h",
                 "extractor.bottom_lock", "extractor.feature_case", "controller.delta_s",
                 "controller.theta_d", "altitude_true")


def _float_or_none(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return None


def _build_info(ssp_path: Path) -> Dict[str, Optional[str]]:
    """What the run was built from: the cache key (default SSP) and the git
    commit of the sources when they are a git checkout."""
    import subprocess
    info: Dict[str, Optional[str]] = {"key": None, "git_commit": None}
    name = Path(ssp_path).parent.name
    if name.startswith("build-"):
        info["key"] = name[len("build-"):]
    root = Path(__file__).resolve().parent.parent
    if (root / ".git").exists():
        try:
            r = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                               text=True, timeout=5)
            if r.returncode == 0:
                info["git_commit"] = r.stdout.strip()
        except (OSError, subprocess.SubprocessError):
            pass
    return info


def _is_file_spec(terrain: str) -> bool:
    from components.seabed import BUILTIN_SEABEDS, parse_random_spec
    key = terrain.strip()
    if key.lower() in BUILTIN_SEABEDS:
        return False
    try:
        return parse_random_spec(key) is None
    except ValueError:
        return True


def _altitude(seabed, x, y, z) -> np.ndarray:
    """True altitude (m) at every sample; NaN where the vehicle is outside a
    gridded seabed (the run then stops with the SounderArray's error, but the
    vehicle may have left the grid up to one sonar period earlier)."""
    from components.seabed import SeabedOutOfBounds
    from .evaluate import altitude_true
    x, y, z = (np.asarray(a, float) for a in (x, y, z))
    try:
        return altitude_true(seabed, x, y, z)
    except SeabedOutOfBounds:
        x0, x1, y0, y1 = seabed.bounds
        inside = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
        out = np.full(x.shape, np.nan)
        if inside.any():
            out[inside] = altitude_true(seabed, x[inside], y[inside], z[inside])
        return out




def _remove_if_empty(path: Optional[Path]) -> None:
    if path is not None:
        try:
            path.rmdir()
        except OSError:
            pass


def _fmu_resource_dirs(desc, comp: str, dest: Path) -> Tuple[Path, ...]:
    """Unpack a component's resources (shipped terrain files) for evaluation."""
    import zipfile
    try:
        fmu = desc.component_path(comp)
        with zipfile.ZipFile(fmu) as z:
            members = [m for m in z.namelist() if m.startswith("resources/") and not m.endswith(".py")
                       and "/pythonfmu/" not in m and "/components/" not in m]
            z.extractall(dest, members)
        return (dest / "resources",)
    except Exception:  # noqa: BLE001 - evaluation falls back to cwd-relative terrain
        return ()


def _apply_monitor(out: RunOutcome, monitor) -> RunOutcome:
    """Engines without a run-time hook: apply the monitor to the whole run
    afterwards and truncate there (same rows as the fmpy master would keep)."""
    if monitor is None or not len(out.time):
        return out
    hit = monitor(out.time, out.data, 0, len(out.time) - 1)
    if hit is None:
        return out
    row, why, *st = hit
    out.time = out.time[:row + 1]
    out.data = {k: v[:row + 1] for k, v in out.data.items()}
    out.status, out.reason, out.t_end = (st[0] if st else "stopped"), why, float(out.time[-1])
    return out


def _run_engine(cfg, desc, overrides, steps, stop, monitor, out_dir, sink=None) -> RunOutcome:
    if cfg.engine == "fmpy":
        m = Master(desc, coupling=cfg.coupling, step_sizes=steps, parameters=overrides)
        if sink is not None:
            # the result file is opened (and the folder found writable) before the FMUs load
            sink.open([f"{name}.{v.name}" for name in m.order for v in m.comps[name].md.modelVariables
                       if v.causality == "output" and v.type in ("Real", "Boolean", "Integer")])
        return m.run(stop, progress=cfg.progress, monitor=monitor, sink=sink)
    if cfg.engine == "reference":
        from .reference import run_reference_outcome
        out = run_reference_outcome(desc, overrides, steps, stop, coupling=cfg.coupling)
        return _apply_monitor(out, monitor)
    if cfg.engine == "libcosim":
        from .engines import run_libcosim
        return run_libcosim(desc, overrides, steps, stop, out_dir=out_dir, monitor=monitor)
    if cfg.engine == "ecos":
        from .engines import run_ecos
        return run_ecos(desc, overrides, steps, stop, out_dir=out_dir, monitor=monitor)
    raise RunError(f"--engine {cfg.engine!r}")  # pragma: no cover
