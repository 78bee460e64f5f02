"""Our master (both couplings, and single rate) against the other engines on
one scenario: max differences of depth, pitch and true altitude, wall
times, and each run's summary (the numbers of docs/interoperability.md).
``python -m tfcosim.studies compare``.
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Dict, Optional, Sequence

import numpy as np

from ..cosim.master import RunOutcome
from ..engines.base import EngineError
from ..engines.ecos import run_ecos
from ..engines.ecos_emulator import emulate_ecos
from ..engines.fmpy_ssp import run_fmpy_ssp
from ..engines.libcosim import run_libcosim
from ..engines.registry import get_engine

__all__ = ["COMPARED", "max_differences", "compare_engines", "add_arguments", "main"]

COMPARED = ("vehicle.z", "vehicle.theta", "altitude_true")


def _altitude(desc, params, out: RunOutcome) -> np.ndarray:
    from tfcosim_physics.seabed import load_seabed
    from ..mission.evaluate import altitude_true
    terrain = str(params.get(("sounders", "terrain"), "table3"))
    seabed = load_seabed(terrain)
    return altitude_true(seabed, out.data["vehicle.x"], out.data["vehicle.y"], out.data["vehicle.z"])


def max_differences(a: RunOutcome, b: RunOutcome, alt_a=None, alt_b=None) -> Dict[str, float]:
    """Max |a - b| of vehicle.z, vehicle.theta and altitude_true over the
    common rows (NaN rows ignored)."""
    n = min(len(a.time), len(b.time))
    out = {}
    for col in COMPARED:
        if col == "altitude_true":
            if alt_a is None or alt_b is None:
                continue
            x, y = alt_a[:n], alt_b[:n]
        else:
            x, y = a.data[col][:n], b.data[col][:n]
        d = np.abs(np.asarray(x, float) - np.asarray(y, float))
        out[col] = float(np.nanmax(d)) if np.isfinite(d).any() else float("nan")
    return out


def compare_engines(ssp_path, scenario: str = "table3", stop: Optional[float] = None,
                    engines: Sequence[str] = ("libcosim", "libcosim-osp", "ecos", "ecos-emulation",
                                              "fmpy-ssp"),
                    fmi3_dir=None) -> Dict[str, Any]:
    """Run our master (both couplings) and each engine on one scenario and
    return the max differences and wall times (the numbers of
    docs/interoperability.md)."""
    import tempfile
    import shutil
    from ..mission import scenarios
    from .. import ssp as sspmod

    scen = scenarios.get(scenario)
    sets = list(scen.parameter_sets) or None
    tmp = Path(tempfile.mkdtemp(prefix="tfcosim_compare_"))
    try:
        desc = sspmod.read_ssp(ssp_path, sets, extract_dir=tmp / "ssp")
        if stop is None:
            stop = scen.full_stop_s
        params = dict(desc.parameters)
        runs: Dict[str, RunOutcome] = {}
        alts: Dict[str, np.ndarray] = {}
        result: Dict[str, Any] = {"scenario": scenario, "stop_time_s": stop, "runs": {}, "differences": {}}
        ours = get_engine("fmpy")
        for coupling in ("gauss-seidel", "jacobi"):
            runs[f"master-{coupling}"] = ours.run(desc, None, None, stop, coupling=coupling)
        single = {c.name: desc.base_step for c in desc.components}
        runs["master-jacobi-single-rate"] = ours.run(desc, None, single, stop, coupling="jacobi")
        for e in engines:
            try:
                if e == "libcosim":
                    o = run_libcosim(desc, None, None, stop, out_dir=tmp / e)
                elif e == "libcosim-osp":
                    o = run_libcosim(desc, None, None, stop, out_dir=tmp / e, system="osp")
                elif e == "ecos":
                    o = run_ecos(desc, None, None, stop, out_dir=tmp / e)
                elif e == "ecos-structure":
                    o = run_ecos(desc, None, None, stop, out_dir=tmp / e, system="structure")
                elif e == "ecos-emulation":
                    o = emulate_ecos(desc, None, None, stop)
                elif e == "ecos-fmi3":
                    fmus = {c.name: Path(fmi3_dir) / f"{c.model_name}.fmu" for c in desc.components}
                    o = run_ecos(desc, None, None, stop, out_dir=tmp / e, fmus=fmus)
                elif e == "fmpy-ssp":
                    o = run_fmpy_ssp(ssp_path, desc, stop)
                else:
                    raise EngineError(f"unknown engine {e!r}")
            except EngineError as exc:
                result["runs"][e] = {"status": "cannot run", "reason": str(exc)}
                continue
            runs[e] = o
        for name, o in runs.items():
            alts[name] = _altitude(desc, params, o) if len(o.time) else np.zeros(0)
            info = getattr(o, "engine_info", {})
            result["runs"][name] = {
                "status": o.status, "reason": o.reason, "rows": int(len(o.time)),
                "wall_time_s": round(o.wall_time_s, 3),
                "wall_per_step_us": info.get("wall_per_step_us",
                                             o.wall_time_s / max(len(o.time) - 1, 1) * 1e6),
                "system": info.get("system"), "rate_issues": info.get("rate_issues", [])}
            ok = np.isfinite(alts[name])
            if ok.any():
                from ..mission.evaluate import summarize
                goal = scenarios.goal_of(params, scen)
                summ = summarize(o.time[ok], alts[name][ok], scenarios.h_d_of(params, scen),
                                 o.data["vehicle.x"][ok], o.data["vehicle.y"][ok], goal)
                result["runs"][name]["summary"] = {k: summ.get(k) for k in (
                    "max_abs_altitude_error_m", "rms_altitude_error_m", "min_clearance_m", "settle_time_s")}
        refs = {"libcosim": ["master-jacobi", "master-gauss-seidel"],
                "libcosim-osp": ["master-jacobi", "libcosim"],
                "ecos": ["ecos-emulation", "master-jacobi", "master-gauss-seidel"],
                "ecos-structure": ["ecos"], "ecos-fmi3": ["ecos", "ecos-structure"],
                "ecos-emulation": ["master-jacobi"],
                "fmpy-ssp": ["master-jacobi-single-rate", "master-gauss-seidel"],
                "master-jacobi": ["master-gauss-seidel"]}
        for name, against in refs.items():
            for ref in against:
                if name in runs and ref in runs:
                    result["differences"][f"{name} vs {ref}"] = max_differences(
                        runs[name], runs[ref], alts[name], alts[ref])
        return result
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def add_arguments(c: argparse.ArgumentParser) -> None:
    """The options of ``python -m tfcosim.studies compare``."""
    c.add_argument("--ssp", default="build/terrain_following.ssp")
    c.add_argument("--scenario", default="table3")
    c.add_argument("--stop", type=float, default=None)
    c.add_argument("--engines", default="libcosim,libcosim-osp,ecos,ecos-emulation,fmpy-ssp")
    c.add_argument("--fmi3-dir", default=None, help="folder of FMI 3 builds (python -m tfcosim.build.fmi3 DIR)")
    c.add_argument("--json", default=None)


def main(args) -> int:
    """Run :func:`compare_engines` and print the runs, summaries and differences."""
    res = compare_engines(args.ssp, args.scenario, args.stop, args.engines.split(","), args.fmi3_dir)
    print(f"scenario {res['scenario']}, {res['stop_time_s']:g} s")
    for name, r in res["runs"].items():
        print(f"  {name:28s} {r.get('status'):10s} rows {r.get('rows', '-')!s:>6} "
              f"{(r.get('wall_per_step_us') or float('nan')):8.1f} us/step  {r.get('system') or ''} "
              f"{r.get('reason', '')}")
    for name, r in res["runs"].items():
        if r.get("summary"):
            print(f"  {name:28s} " + "  ".join(f"{k} {v:.3f}" for k, v in r["summary"].items()
                                               if isinstance(v, (int, float))))
    for pair, d in res["differences"].items():
        print(f"  {pair:50s} " + "  ".join(f"{k} {v:.3g}" for k, v in d.items()))
    if args.json:
        from ..util.files import write_json
        write_json(Path(args.json), res)
    return 0
