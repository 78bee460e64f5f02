"""Where the fmpy-master run spends its time: one cProfile'd run.

cProfile follows the FMUs' Python code too (pythonfmu calls it back on the
same thread), so every function can be put in one of four bins by its file:

``physics``   ``components/`` (the equations, as shipped inside the FMUs)
``fmu``       the FMU wrappers and pythonfmu's Python side (``tfcosim_*``
              in the FMU resources, ``pythonfmu/``)
``master``    the co-simulation core (``tfcosim/cosim/master.py`` and the modules
              of its tick loop: ``algorithms``, ``exchange``, ``observers``,
              ``schedule``, ``values``); its own time includes the ctypes
              calls and pythonfmu's C++ runtime, which cProfile cannot see
``other``     everything else (fmpy set-up, numpy's Python layer, ...)

Built-in functions (``math.sin``, ``ndarray.take``) are charged to the bin
of their callers, in proportion to the time spent from each caller.
Profiling slows Python code down more than C code, so the fractions are a
guide; the unprofiled split is (a) vs (b) in the mission table.
"""
from __future__ import annotations

import cProfile
import pstats
from pathlib import Path
from typing import Dict, List

__all__ = ["profile_master", "categorize"]

_REPO = Path(__file__).resolve().parent.parent
#: the master's modules (the tick loop and its set-up)
_CORE = tuple(f"tfcosim/{m}.py" for m in ("master", "algorithms", "exchange", "observers", "schedule", "values",
                                          "wiring", "fmuload", "errors"))


def categorize(filename: str) -> str:
    f = filename.replace("\\", "/")
    if f == "~" or f.startswith("<"):
        return "builtin"
    if "/components/" in f:
        return "physics"
    if "/pythonfmu/" in f or "/resources/tfcosim_" in f or "/fmus/" in f:
        return "fmu"
    if f.endswith(_CORE):
        return "master"
    return "other"


def _short(filename: str) -> str:
    f = filename.replace("\\", "/")
    if "/resources/" in f:
        return "<fmu>/resources/" + f.split("/resources/", 1)[1]
    if "site-packages/" in f:
        return f.split("site-packages/", 1)[1]
    try:
        return str(Path(f).resolve().relative_to(_REPO))
    except ValueError:
        return f


def _label(key) -> str:
    filename, line, name = key
    if filename == "~":
        return name
    return f"{_short(filename)}:{line}({name})"


def profile_master(desc, stop: float, top: int = 15) -> Dict:
    from tfcosim.cosim.master import Master
    m = Master(desc)
    prof = cProfile.Profile()
    prof.enable()
    out = m.run(stop)
    prof.disable()
    if out.status != "ok":
        raise RuntimeError(f"profiled run failed: {out.status}: {out.reason}")
    st = pstats.Stats(prof)
    stats = st.stats  # key -> (cc, nc, tt, ct, callers)
    bins = {"physics": 0.0, "fmu": 0.0, "master": 0.0, "other": 0.0}
    cat = {k: categorize(k[0]) for k in stats}
    for key, (cc, nc, tt, ct, callers) in stats.items():
        c = cat[key]
        if c != "builtin":
            bins[c] += tt
            continue
        # a built-in: charge it to its callers' bins, by the time from each
        from_callers = {ck: v[2] for ck, v in callers.items()}
        total = sum(from_callers.values())
        if total <= 0:
            bins["other"] += tt
            continue
        for ck, t_from in from_callers.items():
            cc_ = cat.get(ck, categorize(ck[0]))
            bins[cc_ if cc_ != "builtin" else "other"] += tt * t_from / total
    total = sum(bins.values())
    # FMI calls that crossed into Python: the slave methods pythonfmu's C++ runtime calls
    entry = {"do_step", "get_real", "get_integer", "get_boolean", "get_string", "set_real", "set_integer",
             "set_boolean", "set_string"}
    fmi_calls = {}
    for key, (cc, nc, tt, ct, callers) in stats.items():
        if cat[key] == "fmu" and key[2] in entry:
            fmi_calls[key[2]] = fmi_calls.get(key[2], 0) + nc
    rows: List[Dict] = []
    for key, (cc, nc, tt, ct, callers) in sorted(stats.items(), key=lambda kv: -kv[1][2])[:top]:
        rows.append({"function": _label(key), "bin": cat[key], "ncalls": nc, "tottime_s": tt, "cumtime_s": ct})
    return {"stop_time_s": stop, "profiled_total_s": total, "unprofiled_master_wall_s": None,
            "fmi_calls_into_python": fmi_calls, "fmi_calls_total": sum(fmi_calls.values()),
            "bins_s": bins, "bins_fraction": {k: v / total for k, v in bins.items()}, "top_by_tottime": rows}
