"""One run of the terrain-following system: scenario -> engine -> result files.

This layer knows our system (component names, the terrain parameter, the
mission geometry); :mod:`tfcosim.master` does not. ``run_mission`` is what
``tfcosim run`` calls; studies call it too.
"""
from __future__ import annotations

import math
import shutil
import tempfile
import time as _time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from components.vehicle import VehicleParams

from .master import COUPLINGS, Master, RunOutcome
from .results import write_csv, write_json

__all__ = ["RunConfig", "RunResult", "run_mission", "parse_set", "ENGINES", "SCENARIOS",
           "default_ssp_path", "ensure_built", "RunError", "SetupError"]

ENGINES = ("fmpy", "reference", "libcosim", "ecos")
#: scenario name -> parameter set (SSV) inside the SSP; None = the archive's own bindings
SCENARIOS = {"table3": None, "profile2d": "profile2d", "baseline": "baseline_altimeter",
             "baseline-profile2d": ["profile2d", "baseline_altimeter"]}
BASE_STEP = 0.02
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


def default_ssp_path() -> Path:
    return Path.cwd() / "build" / "terrain_following.ssp"


def ensure_built(ssp_path: Path, quiet: bool = True) -> Path:
    """Build the FMUs and the SSP if ``ssp_path`` is the default and missing."""
    if ssp_path.exists():
        return ssp_path
    if ssp_path.resolve() != default_ssp_path().resolve():
        raise RunError(f"--ssp {ssp_path}: no such file")
    from .build import build_all
    build_all(ssp_path.parent, quiet=quiet)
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
    stop_on_contact: bool = False
    progress: bool = True
    plots: bool = True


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


def _new_out_dir() -> Path:
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path.cwd() / "runs" / stamp
    p, i = base, 1
    while p.exists():
        i += 1
        p = base.with_name(f"{stamp}-{i}")
    return p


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
    ov.update(cfg.sets)
    return ov


def _stop_time(cfg: RunConfig, params: Mapping[Tuple[str, str], object], desc_stop: Optional[float]) -> float:
    if cfg.stop_time is not None:
        st = cfg.stop_time
        if not (isinstance(st, (int, float)) and math.isfinite(st) and st > 0):
            raise RunError(f"--stop-time {st!r}: must be a positive number of seconds")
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


def run_mission(cfg: RunConfig, out_dir: Optional[Path] = None) -> RunResult:
    """Run one mission and write ``results.csv``, ``summary.json`` and plots.

    Raises :class:`RunError`, :class:`~tfcosim.master.MasterError` or
    :class:`~tfcosim.ssp.SspError` for bad input before anything runs; a
    failure during the run is reported in the result (status != "ok") with
    the partial results written.
    """
    from . import ssp as sspmod
    from components.seabed import load_seabed
    from .evaluate import summarize

    if cfg.engine not in ENGINES:
        raise RunError(f"--engine {cfg.engine!r}: choose one of {', '.join(ENGINES)}")
    if cfg.coupling not in COUPLINGS:
        raise RunError(f"--coupling {cfg.coupling!r}: choose one of {', '.join(COUPLINGS)}")
    if cfg.scenario not in SCENARIOS:
        raise RunError(f"--scenario {cfg.scenario!r}: choose one of {', '.join(SCENARIOS)}")
    ssp_path = Path(cfg.ssp) if cfg.ssp else default_ssp_path()
    ssp_path = ensure_built(ssp_path)
    psets = SCENARIOS[cfg.scenario]
    psets = [] if psets is None else ([psets] if isinstance(psets, str) else list(psets))
    psets += list(cfg.parameter_sets)
    tmp = Path(tempfile.mkdtemp(prefix="tfcosim_ssp_"))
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
        stop = _stop_time(cfg, params, desc.stop_time)

        terrain = str(params.get(("sounders", "terrain"), "table3"))
        sounder_res = tmp / "_sounder_resources"
        try:
            seabed = load_seabed(terrain, search_dirs=_fmu_resource_dirs(desc, "sounders", sounder_res))
        except ValueError as e:   # SeabedError: name the FMU's resources, not our temporary copy
            raise RunError(str(e).replace(str(sounder_res / "resources"), "<SounderArray.fmu>/resources")) from None
        h_d = float(params.get(("extractor", "h_d"), 10.0))
        goal = (float(params.get(("controller", "x_goal"), 400.0)),
                float(params.get(("controller", "y_goal"), 400.0)))

        from .evaluate import GOAL_TOLERANCE_M, HULL_RADIUS_M
        stop_at_goal = cfg.stop_time is None

        def monitor(time, data, k0, k1):
            x, y = data["vehicle.x"][k0:k1 + 1], data["vehicle.y"][k0:k1 + 1]
            if cfg.stop_on_contact:
                alt = _altitude(seabed, x, y, data["vehicle.z"][k0:k1 + 1])
                bad = np.flatnonzero(alt < HULL_RADIUS_M)
                if bad.size:
                    row = k0 + int(bad[0])
                    return row, f"seabed contact at t={time[row]:g} s (altitude {alt[bad[0]]:.2f} m)"
            if stop_at_goal:
                near = np.flatnonzero(np.hypot(x - goal[0], y - goal[1]) < GOAL_TOLERANCE_M)
                if near.size:
                    row = k0 + int(near[0])
                    return row, f"goal reached at t={time[row]:g} s", "ok"
            return None

        out_dir = Path(out_dir) if out_dir else _new_out_dir()
        created = _mkdir(out_dir)
        wall0 = _time.perf_counter()
        try:
            outcome = _run_engine(cfg, desc, overrides, steps, stop, monitor, out_dir)
        except BaseException:
            _remove_if_empty(created)
            raise
        wall = _time.perf_counter() - wall0
        if outcome.status == "failed" and not len(outcome.time):
            # rejected before the first step (an FMU refused a parameter or
            # its initial inputs): bad input, nothing to write
            _remove_if_empty(created)
            raise SetupError(outcome.reason)

        # evaluation on the base grid, from the same seabed model
        cols = list(outcome.columns)
        if outcome.data:
            alt = _altitude(seabed, outcome.data["vehicle.x"], outcome.data["vehicle.y"],
                            outcome.data["vehicle.z"])
            outcome.data["altitude_true"] = alt
            cols.append("altitude_true")
            ok = np.isfinite(alt)   # NaN where the vehicle is outside a gridded terrain
            if ok.any():
                summ = summarize(outcome.time[ok], alt[ok], h_d, outcome.data["vehicle.x"][ok],
                                 outcome.data["vehicle.y"][ok], goal)
            else:
                summ = summarize(np.zeros(1), np.full(1, np.nan), h_d, np.zeros(1), np.zeros(1), goal)
            if not ok.all():
                summ["rows_outside_terrain"] = int(np.count_nonzero(~ok))
        else:
            summ = summarize(np.zeros(1), np.full(1, np.nan), h_d, np.zeros(1), np.zeros(1), goal)
        summ.update({
            "status": outcome.status, "reason": outcome.reason, "t_end_s": outcome.t_end,
            "wall_time_s": wall, "engine": cfg.engine, "coupling": cfg.coupling,
            "scenario": cfg.scenario, "parameter_sets": psets, "terrain": terrain,
            "h_d_m": h_d, "stop_time_s": stop,
            "real_time_factor": (outcome.t_end / wall) if wall > 0 else None,
            "steps_s": {c.name: (steps.get(c.name) or c.step_size or desc.base_step or BASE_STEP)
                        for c in desc.components},
            "overrides": {f"{c}.{v}": (val if isinstance(val, (int, float, bool)) else str(val))
                          for (c, v), val in overrides.items()},
            "ssp": str(ssp_path),
        })
        info = getattr(outcome, "engine_info", None)
        if info:   # external engines: their own transfer rule and rates, not our --coupling
            summ["engine_info"] = info
            summ["coupling"] = info.get("rule", info.get("coupling", f"{cfg.engine} fixed-step"))
        if outcome.data:
            from .evaluate import onsets, saturation_fraction
            lock = outcome.data.get("extractor.bottom_lock")
            summ["lost_bottom_lock_events"] = onsets(lock < 0.5) if lock is not None else 0
            ds = outcome.data.get("controller.delta_s")
            lim = float(params.get(("vehicle", "delta_s_max"), VehicleParams.delta_s_max))
            summ["stern_plane_saturation_fraction"] = saturation_fraction(ds, lim) if ds is not None else None
        with _sigint_deferred():   # a Ctrl-C now waits until both files are complete
            write_csv(out_dir / "results.csv", outcome.time, outcome.data, cols)
            write_json(out_dir / "summary.json", summ)
        if cfg.plots and outcome.data and len(outcome.time) > 2:
            from .plots import plot_run
            try:
                plot_run(out_dir, outcome.time, outcome.data, seabed, h_d, summ)
            except Exception as e:  # noqa: BLE001 - a plot must never lose a result
                summ["plot_error"] = str(e)
                write_json(out_dir / "summary.json", summ)
        return RunResult(out_dir, summ, outcome)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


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


def _mkdir(path: Path) -> Optional[Path]:
    """Create ``path`` (and parents); return it if this call created it."""
    existed = path.exists()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RunError(f"--out {path}: cannot create the folder ({e.strerror or e})") from None
    if not path.is_dir():
        raise RunError(f"--out {path}: not a folder")
    return None if existed else path


def _remove_if_empty(path: Optional[Path]) -> None:
    if path is not None:
        try:
            path.rmdir()
        except OSError:
            pass


class _sigint_deferred:
    """Hold SIGINT while result files are written; re-raise it afterwards."""

    def __enter__(self):
        import signal
        import threading
        self._got, self._prev = False, None
        if threading.current_thread() is threading.main_thread():
            prev = signal.getsignal(signal.SIGINT)
            if prev is not signal.SIG_IGN:
                self._prev = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum, frame):
        self._got = True

    def __exit__(self, *exc):
        import signal
        if self._prev is not None:
            signal.signal(signal.SIGINT, self._prev)
        if self._got and exc[0] is None:
            raise KeyboardInterrupt
        return False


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


def _run_engine(cfg, desc, overrides, steps, stop, monitor, out_dir) -> RunOutcome:
    if cfg.engine == "fmpy":
        m = Master(desc, coupling=cfg.coupling, step_sizes=steps, parameters=overrides)
        return m.run(stop, progress=cfg.progress, monitor=monitor)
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
