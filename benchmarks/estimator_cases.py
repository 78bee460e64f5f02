"""Seabeds and conditions the seabed estimator is judged on, and a runner
for distributions over seeds (in-process reference loop, fast).

Two disjoint sets (``docs/results.md``, "Estimator: tuning and validation"):

* ``TUNING``: the cases the estimator's design was checked on while it was
  built (seeds 0-49);
* ``VALIDATION``: other flank angles, wavelengths, step heights, a
  pinnacle, another roughness field, seeds 1000-1099 -- evaluated only,
  never tuned on.

Every terrain is a seabed object built in memory: profiles along x
(:class:`components.seabed.profile.Profile2D` -- ridges with sharp crests,
steps), a Gaussian pinnacle (:class:`GaussianSeabed`), or a regular grid
(:class:`components.seabed.grid.GridSeabed`, the path ``--terrain`` takes
for a grid file) for sinusoids and Table 3 with random roughness. A profile
mission flies north from x = 0 at 20 m altitude over a 150 m flat lead-in.

``python -m benchmarks.estimator_cases tuning|validation [--seeds N]``
prints the distribution (median, 95th percentile, worst) per case family.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from functools import lru_cache
from typing import Callable, Dict, List, Mapping, NamedTuple, Sequence

import numpy as np

__all__ = ["Case", "TUNING", "VALIDATION", "mission_params", "run_case", "distribution", "main"]

LEAD_IN_M = 150.0          # flat start of a profile mission (m)
BASE_DEPTH_M = 100.0       # depth of the flat parts (m)
START_ALTITUDE_M = 20.0    # a profile mission starts this high above the seabed (m)


class Case(NamedTuple):
    """One mission: a seabed builder, the track and conditions."""
    name: str
    family: str                       # ridge, step, sinusoid, rough, pinnacle, table3, noise, spikes, h_d
    seabed: Callable[[], object]      # builds the seabed (cached per name)
    start: tuple = (0.0, 0.0)
    goal: tuple = (700.0, 0.0)
    speed: float = 2.0
    h_d: float = 10.0
    sounders: Mapping = {}            # sounder overrides (noise, dropout, spikes; the seed is added)
    seeded: bool = False              # the case uses the seed (noise, faults, roughness)
    limit_close: float = 0.75         # the targets: too close (m)


# ---------------------------------------------------------------- seabeds
def ridge(angle_deg: float, height: float = 15.0, x0: float = LEAD_IN_M + 100.0):
    """A ridge with straight flanks at ``angle_deg`` and a sharp crest (1 m corners)."""
    from tfcosim_physics.seabed.profile import Profile2D, ProfileCorner
    k = math.tan(math.radians(angle_deg))
    flank = height / k
    corners = (ProfileCorner(x0, -k, 1.0), ProfileCorner(x0 + flank, 2 * k, 1.0),
               ProfileCorner(x0 + 2 * flank, -k, 1.0))
    return Profile2D(BASE_DEPTH_M, corners, (), (), name=f"ridge{angle_deg:g}")


def steps(rise: float, x_up: float = LEAD_IN_M + 150.0, x_down: float = LEAD_IN_M + 350.0):
    """A plateau: a step up of ``rise`` metres, then down again (0.3 m tanh half-width)."""
    from tfcosim_physics.seabed.profile import Profile2D, ProfileStep
    return Profile2D(BASE_DEPTH_M, (), (ProfileStep(x_up, rise, 0.3), ProfileStep(x_down, -rise, 0.3)), (),
                     name=f"step{rise:g}")


def sinusoid(amplitude: float, wavelength: float, x0: float = LEAD_IN_M + 50.0, length: float = 800.0):
    """``depth = base - amplitude sin(2 pi (x - x0) / wavelength)`` beyond ``x0``,
    on a grid of 0.25 m along x."""
    from tfcosim_physics.seabed.grid import GridSeabed
    x = np.arange(-50.0, length + 50.0 + 1e-9, 0.25)
    y = np.array([-60.0, 0.0, 60.0])
    d = BASE_DEPTH_M - amplitude * np.where(x > x0, np.sin(2 * np.pi * (x - x0) / wavelength), 0.0)
    return GridSeabed(x, y, np.repeat(d[:, None], 3, axis=1), name=f"sin{amplitude:g}x{wavelength:g}")


def rough_table3(rms: float, seed: int, corr: float = 5.0, spacing: float = 1.0):
    """Table 3 plus Gaussian-correlated random roughness of RMS ``rms`` (m)
    and correlation length ``corr`` (m) on a grid of ``spacing`` metres."""
    from tfcosim_physics.seabed.analytic import TABLE3, TABLE3_BASE_DEPTH, GaussianSeabed
    from tfcosim_physics.seabed.grid import GridSeabed
    ax = np.arange(-460.0, 460.0 + 1e-9, spacing)
    X, Y = np.meshgrid(ax, ax, indexing="ij")
    smooth = GaussianSeabed(TABLE3_BASE_DEPTH, TABLE3).depth_array(X, Y)
    rng = np.random.default_rng(seed)
    k = np.fft.fftfreq(ax.size, spacing) * 2 * np.pi
    filt = np.exp(-0.25 * corr * corr * (k[:, None] ** 2 + k[None, :] ** 2))
    r = np.real(np.fft.ifft2(np.fft.fft2(rng.standard_normal(X.shape)) * filt))
    r *= rms / r.std()
    return GridSeabed(ax, ax, smooth + r, name=f"table3_rough{rms:g}_{seed}")


def pinnacle(height: float = 5.0, sigma: float = 6.0, x0: float = LEAD_IN_M + 150.0):
    """A flat seabed with one Gaussian pinnacle on the track."""
    from tfcosim_physics.seabed.analytic import GaussianFeature, GaussianSeabed
    return GaussianSeabed(BASE_DEPTH_M, (GaussianFeature("P", x0, 0.0, height, sigma),), name="pinnacle")


def table3():
    from tfcosim_physics.seabed import load_seabed
    return load_seabed("table3")


@lru_cache(maxsize=8)
def _cached(key: str, builder: Callable[[], object]):
    return builder()


# ------------------------------------------------------------ the missions
T3 = dict(start=(-400.0, -400.0), goal=(400.0, 400.0))
NOISE = {"noise_std": 0.5, "dropout_prob": 0.5}
SPIKES = {"spike_prob": 0.05, "spike_range": 10.0}


def _cases(ridges, waves, rises, rough_seed, extra) -> List[Case]:
    out = [Case(f"ridge{a:g}", "ridge", lambda a=a: ridge(a)) for a in ridges]
    out += [Case(f"sin{a:g}x{w:g}", "sinusoid", lambda a=a, w=w: sinusoid(a, w)) for a, w in waves]
    out += [Case(f"step{r:g}", "step", lambda r=r: steps(r), limit_close=1.0) for r in rises]
    out += [Case(f"rough0.5_{rough_seed}", "rough", lambda: rough_table3(0.5, rough_seed), **T3, limit_close=1.0)]
    out += extra
    return out


TUNING: List[Case] = _cases(
    (15.0, 25.0), ((5.0, 60.0),), (3.0,), 1,
    [Case("table3_u1", "table3", table3, speed=1.0, **T3), Case("table3_u2", "table3", table3, **T3),
     Case("table3_u3", "table3", table3, speed=3.0, **T3),
     Case("h_d5", "h_d", table3, h_d=5.0, **T3), Case("h_d20", "h_d", table3, h_d=20.0, **T3),
     Case("noise_u2", "noise", table3, sounders=NOISE, seeded=True, limit_close=0.5, **T3),
     Case("noise_u3", "noise", table3, speed=3.0, sounders=NOISE, seeded=True, limit_close=0.5, **T3),
     Case("spikes_t3", "spikes", table3, sounders=SPIKES, seeded=True, **T3),
     Case("spikes_step3", "spikes", lambda: steps(3.0), sounders=SPIKES, seeded=True, limit_close=1.0)])

VALIDATION: List[Case] = _cases(
    (10.0, 20.0), ((3.0, 40.0), (4.0, 80.0)), (2.0, 4.0), 7,
    [Case("pinnacle", "pinnacle", pinnacle),
     Case("h_d3", "h_d", table3, h_d=3.0, **T3), Case("h_d30", "h_d", table3, h_d=30.0, **T3),
     Case("noise_u2", "noise", table3, sounders=NOISE, seeded=True, limit_close=0.5, **T3),
     Case("noise_u3", "noise", table3, speed=3.0, sounders=NOISE, seeded=True, limit_close=0.5, **T3),
     Case("spikes_t3", "spikes", table3, sounders=SPIKES, seeded=True, **T3),
     Case("spikes_pinnacle", "spikes", pinnacle, sounders=SPIKES, seeded=True, limit_close=1.0),
     Case("spikes_step2", "spikes", lambda: steps(2.0), sounders=SPIKES, seeded=True, limit_close=1.0)])

TUNING_SEEDS = range(0, 50)
VALIDATION_SEEDS = range(1000, 1100)


@lru_cache(maxsize=4)
def _base_params(sets: tuple) -> str:
    """The committed SSP sources' bindings for the parameter sets ``sets``
    (``repr`` of the per-component mapping, so the cache hands out copies)."""
    import tempfile
    from pathlib import Path
    from tfcosim import ssp
    from tfcosim.engines.reference_loop import params_from_description
    src = Path(ssp.SOURCE_DIR)
    with tempfile.TemporaryDirectory() as tmp:
        fmus = {}
        for comp, model in (("vehicle", "AuvDynamics"), ("sounders", "SounderArray"),
                            ("extractor", "TerrainExtractor"), ("controller", "BacksteppingController")):
            p = Path(tmp) / f"{model}.fmu"
            p.write_bytes(b"dummy FMU")
            fmus[comp] = p
        arc = ssp.pack_ssp(src / "terrain_following.ssd", fmus, sorted((src / "parameters").glob("*.ssv")),
                           Path(tmp) / "tf.ssp")
        desc = ssp.read_ssp(arc, parameter_set=list(sets), extract_dir=Path(tmp) / "x")
        return repr(params_from_description(desc))


def mission_params(sets: Sequence[str] = ()) -> Dict[str, Dict[str, object]]:
    """Per-component parameters of the mission (default sets + ``sets``)."""
    return eval(_base_params(tuple(sets)))      # noqa: S307 - our own repr of numbers and strings


def run_case(case: Case, seed: int = 0, overrides: Mapping[str, object] | None = None,
             sets: Sequence[str] = ()) -> Dict[str, object]:
    """Fly ``case`` once (the sounders' and a roughness field's seed ``seed``)
    with the mission's parameters plus ``overrides`` (``"component.name"``);
    returns the :func:`tfcosim.evaluate.summarize` metrics plus ``sat``
    (stern plane saturated after settling) and ``case``/``seed``."""
    from tfcosim_physics.sounders import SounderArray, SounderParams
    from tfcosim_physics.vehicle import VehicleParams
    from tfcosim.mission.evaluate import SETTLE_BAND_M, saturation_fraction, summarize
    from tfcosim.engines.reference_loop import build_system, reference_blocks, reference_schedule
    import dataclasses
    p = mission_params(sets)
    seabed = _cached(case.name, case.seabed)
    sx, sy = case.start
    gx, gy = case.goal
    z0 = seabed.depth(sx, sy) - (40.0 if case.start == T3["start"] else START_ALTITUDE_M)
    p["vehicle"].update(x0=sx, y0=sy, z0=z0, psi0=math.atan2(gy - sy, gx - sx), u0=case.speed)
    p["controller"].update(u_ref=case.speed, x_goal=gx, y_goal=gy)
    p["extractor"]["h_d"] = case.h_d
    p["sounders"].update(case.sounders)
    if case.seeded:
        p["sounders"]["seed"] = seed
    for key, value in (overrides or {}).items():
        comp, name = key.split(".")
        p[comp][name] = value
    p["sounders"].pop("terrain", None)
    sysm = build_system(p)
    names = {f.name for f in dataclasses.fields(SounderParams)}
    sysm = sysm._replace(sounders=SounderArray(SounderParams(**{k: v for k, v in p["sounders"].items()
                                                                if k in names}), seabed), seabed=seabed)
    sched = reference_schedule()
    stop = math.ceil(1.1 * math.hypot(gx - sx, gy - sy) / case.speed / 0.02) * 0.02
    from tfcosim.engines.reference_loop import columns
    cols = columns()
    ix, iy, iz, ids = (cols.index(c) for c in ("vehicle.x", "vehicle.y", "vehicle.z", "controller.delta_s"))
    rows = []
    for block in reference_blocks(sysm, sched, sched.ticks(stop)):
        rows.append(block[:, [ix, iy, iz, ids]].copy())
        last = rows[-1][-1]
        if math.hypot(last[0] - gx, last[1] - gy) < 10.0:
            break
    arr = np.concatenate(rows)
    near = np.flatnonzero(np.hypot(arr[:, 0] - gx, arr[:, 1] - gy) < 10.0)
    n = int(near[0]) + 1 if near.size else len(arr)
    arr = arr[:n]
    t = np.arange(n) * 0.02
    alt = seabed.depth_array(arr[:, 0], arr[:, 1]) - arr[:, 2]
    s = summarize(t, alt, case.h_d, arr[:, 0], arr[:, 1], (gx, gy))
    inside = np.flatnonzero(np.abs(alt - case.h_d) < SETTLE_BAND_M)
    k = int(inside[0]) if inside.size else n
    s["sat"] = saturation_fraction(arr[k:, 3], VehicleParams.delta_s_max) if k < n else float("nan")
    s["case"], s["seed"] = case.name, seed
    return s


def distribution(values: Sequence[float]) -> tuple:
    """(median, 95th percentile, worst) of ``values``."""
    v = np.asarray(values, float)
    return float(np.median(v)), float(np.percentile(v, 95)), float(np.max(v))


def evaluate(cases: Sequence[Case], seeds: Sequence[int], overrides=None, out=sys.stdout) -> List[Dict]:
    """Every case (seeded cases over ``seeds``, others once); prints one
    line per case: max |err|, too close, sat as median / p95 / worst (and the
    seeds of the worst error and of the closest pass)."""
    rows = []
    for case in cases:
        t0 = time.time()
        res = [run_case(case, sd, overrides) for sd in (seeds if case.seeded else (0,))]
        rows += res
        err = distribution([r["max_abs_altitude_error_m"] for r in res])
        below = distribution([r["max_error_below_m"] or 0.0 for r in res])
        sat = distribution([r["sat"] for r in res])
        coll = sum(bool(r["collided"]) for r in res)
        worst = max(res, key=lambda r: r["max_abs_altitude_error_m"])["seed"]
        closest = max(res, key=lambda r: r["max_error_below_m"] or 0.0)["seed"]
        print(f"{case.name:16s} n={len(res):3d} err {err[0]:5.2f} {err[1]:5.2f} {err[2]:5.2f} (seed {worst}) | "
              f"close {below[0]:5.2f} {below[1]:5.2f} {below[2]:5.2f} (seed {closest}) | sat% {100*sat[0]:5.1f} "
              f"{100*sat[1]:5.1f} {100*sat[2]:5.1f} | contact {coll} | {time.time() - t0:5.0f}s",
              file=out, flush=True)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.estimator_cases")
    ap.add_argument("set", choices=("tuning", "validation"))
    ap.add_argument("--seeds", type=int, default=None, help="number of seeds (default 50 / 100)")
    ap.add_argument("--only", default="", help="comma-separated case names")
    ap.add_argument("--set-param", action="append", default=[], help="component.name=value")
    ap.add_argument("--first-seed", type=int, default=None,
                    help="first seed (default 0 / 1000); other seeds than the set's own, e.g. 1100 for "
                         "the next hundred validation seeds")
    a = ap.parse_args(argv)
    cases = TUNING if a.set == "tuning" else VALIDATION
    seeds = TUNING_SEEDS if a.set == "tuning" else VALIDATION_SEEDS
    if a.first_seed is not None:
        if a.set == "validation" and a.first_seed < 1000:
            ap.error("--first-seed: validation seeds start at 1000 (below are the tuning seeds)")
        seeds = range(a.first_seed, a.first_seed + (a.seeds if a.seeds is not None else len(seeds)))
    elif a.seeds is not None:
        seeds = seeds[:a.seeds]
    if a.only:
        keep = set(a.only.split(","))
        cases = [c for c in cases if c.name in keep]
    ov = {}
    for kv in a.set_param:
        k, v = kv.split("=")
        ov[k] = float(v) if "." in v or "e" in v else int(v)
    evaluate(cases, seeds, ov)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
