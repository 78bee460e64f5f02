"""Micro-benchmarks: the cost of orchestration itself, with two trivial
FMUs, and the cost of each physics component per call.

Orchestration (:func:`run_micro`):

``mock_clock`` (outputs its time) feeds ``mock_probe`` (records its input),
both pythonfmu FMUs from ``tests/tfcosim/mocks``, both at 50 Hz. The
per-tick cost of a master is the slope of wall time over two run lengths,
so loading and initialisation cancel out. Raw fmpy call costs on the same
FMU (fmpy's Python API and the bare ctypes call the master makes) and a
ctypes call into libc show where a tick goes: ctypes itself, the pythonfmu
C++ -> Python transition, or the master's own Python. :func:`ours_raw_calls`
times the calls of one 50 Hz tick on our AuvDynamics FMU with the launcher
answering get/set in C and, side by side, with every call in Python.

Components (:func:`run_components`): the inputs every component received in
one in-process run of the mission are recorded, then replayed call by call
into a fresh instance of that component alone, so each figure is the cost
of that component's own code (its Python call included) with the inputs of
the real mission; the replayed outputs must equal the recorded ones.
"""
from __future__ import annotations

import ctypes
import shutil
import tempfile
import time
from pathlib import Path
from typing import Dict, Optional

from tfcosim_fmus._share import ENV_NO_SHARE
from tfcosim.mission.scenarios import SCENARIOS
from tfcosim.cosim.schedule import BASE_STEP

from .rowbase import environment, python_physics

__all__ = ["MOCKS", "build_mocks", "run_micro", "ours_raw_calls", "run_components", "COMPONENT_CALLS"]

MOCKS = Path(__file__).resolve().parent.parent / "tests" / "tfcosim" / "mocks"
BASE = BASE_STEP
#: the Table 3 mission's fixed stop time (s)
TABLE3_FULL_STOP_S = SCENARIOS["table3"].full_stop_s


def build_mocks(dest: Path) -> Dict[str, Path]:
    """Build the two mock FMUs into ``dest``.

    Call this before any pythonfmu FMU has run in the process: an FMU that
    runs in-process imports ``pythonfmu`` from its own ``resources/`` when
    the process has not imported it yet, and once that FMU is freed and its
    unzip folder removed, ``import pythonfmu`` gives that copy, whose
    ``FmuBuilder`` packs FMUs without binaries.
    """
    import zipfile
    from pythonfmu import FmuBuilder
    dest.mkdir(parents=True, exist_ok=True)
    out = {name: Path(FmuBuilder.build_FMU(MOCKS / f"{name}.py", dest=dest))
           for name in ("mock_clock", "mock_probe")}
    for name, path in out.items():
        if not any(n.startswith("binaries/") for n in zipfile.ZipFile(path).namelist()):
            import pythonfmu
            raise RuntimeError(f"{path.name} was built without binaries: pythonfmu was imported from "
                               f"{Path(pythonfmu.__file__).parent} (an FMU's resources, not the installed package)")
    return out


def _system(fmus: Dict[str, Path]):
    from tfcosim.ssp import ComponentDesc, ConnectionDesc, SystemDescription
    mime = "application/x-fmu-sharedlibrary"
    comps = [ComponentDesc("clock", fmus["mock_clock"].name, mime, BASE, []),
             ComponentDesc("probe", fmus["mock_probe"].name, mime, BASE, [])]
    conns = [ConnectionDesc("clock", "t_out", "probe", "u")]
    return SystemDescription(name="micro", components=comps, connections=conns, parameters={},
                             base_step=BASE, start_time=0.0, stop_time=None,
                             extract_dir=fmus["mock_clock"].parent)


def _best(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _slope_us(run_ticks, n1: int, n2: int, repeats: int) -> Dict[str, float]:
    """µs per tick from the best wall time of runs of n1 and n2 ticks
    (after one untimed run)."""
    run_ticks(n1)
    w1 = _best(lambda: run_ticks(n1), repeats)
    w2 = _best(lambda: run_ticks(n2), repeats)
    return {"us_per_tick": (w2 - w1) / (n2 - n1) * 1e6, "wall_short_s": w1, "wall_long_s": w2,
            "ticks_short": n1, "ticks_long": n2}


def _master(desc, n1, n2, repeats, loop: str = "c"):
    from tfcosim.cosim.master import Master
    used = []

    def run(n):
        m = Master(desc)
        m.tick_loop = loop
        out = m.run(n * BASE)
        used.append(m.tick_loop_used)
        if out.status != "ok" or int(out.data["probe.n_steps"][-1]) != n:
            raise RuntimeError(f"micro master run: {out.status} {out.reason}")
    res = _slope_us(run, n1, n2, repeats)
    res["tick_loop"] = used[-1]
    # FMI calls the master makes per tick: clock doStep + getReal + getInteger,
    # probe setReal + doStep + getReal + getInteger
    res["fmi_calls_per_tick"] = 7
    return res


def _libcosim(fmus, n1, n2, repeats):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    # FATAL: the FMI Library logs an error for pythonfmu's Integer outputs
    # declared variability="continuous" (the mocks), harmless here
    log_output_level(CosimLogLevel.FATAL)

    def run(n):
        ex = CosimExecution.from_step_size(int(round(BASE * 1e9)))
        c = ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmus["mock_clock"]), instance_name="clock"))
        p = ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmus["mock_probe"]), instance_name="probe"))
        cref = {v.name.decode(): v.reference for v in ex.slave_variables(c)}
        pref = {v.name.decode(): v.reference for v in ex.slave_variables(p)}
        ex.connect_real_variables(c, cref["t_out"], p, pref["u"])
        obs = CosimObserver.create_last_value()
        ex.add_observer(obs)
        if not ex.simulate_until(int(round(n * BASE * 1e9))):
            raise RuntimeError("micro libcosim: simulate_until failed")
        if int(obs.last_integer_values(p, [pref["n_steps"]])[0]) != n:
            raise RuntimeError("micro libcosim: probe did not step every tick")
        del obs, ex
    try:
        return _slope_us(run, n1, n2, repeats)
    finally:
        log_output_level(CosimLogLevel.ERROR)


def _ecos(fmus, n1, n2, repeats):
    from ecospy import EcosSimulation, EcosSimulationStructure

    def run(n):
        st = EcosSimulationStructure()
        st.add_model("clock", str(fmus["mock_clock"]))
        st.add_model("probe", str(fmus["mock_probe"]))
        st.make_real_connection("clock::t_out", "probe::u")
        sim = EcosSimulation(structure=st, step_size=BASE)
        try:
            sim.init()
            sim.step(n)
            if int(sim.get_integer("probe::n_steps")) != n:
                raise RuntimeError("micro ecos: probe did not step every tick")
            sim.terminate()
        finally:
            sim.free()
    return _slope_us(run, n1, n2, repeats)


def _raw_calls(fmu_path: Path, n: int, repeats: int) -> Dict[str, float]:
    """µs per call on one instance of the probe FMU."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(fmu_path), validate=False)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(fmu_path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="probe")
    out = {}
    try:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        h = fmu.component
        dll = fmu.dll
        one_r = (ctypes.c_uint * 1)(vr["seen"])
        one_i = (ctypes.c_uint * 1)(vr["n_steps"])
        one_u = (ctypes.c_uint * 1)(vr["u"])
        buf_r = (ctypes.c_double * 1)()
        buf_i = (ctypes.c_int * 1)()
        do_step, get_real, get_int, set_real = dll.fmi2DoStep, dll.fmi2GetReal, dll.fmi2GetInteger, dll.fmi2SetReal
        t = [0.0]

        def raw_step():
            tt = t[0]
            for _ in range(n):
                do_step(h, tt, BASE, 1)
                tt += BASE
            t[0] = tt

        def api_step():
            tt = t[0]
            for _ in range(n):
                fmu.doStep(tt, BASE)
                tt += BASE
            t[0] = tt

        def raw_get():
            for _ in range(n):
                get_real(h, one_r, 1, buf_r)

        def raw_get_int():
            for _ in range(n):
                get_int(h, one_i, 1, buf_i)

        def raw_set():
            for _ in range(n):
                set_real(h, one_u, 1, buf_r)

        def api_get():
            lst = [vr["seen"]]
            for _ in range(n):
                fmu.getReal(lst)

        libc = ctypes.CDLL(None)
        labs = libc.labs
        labs.argtypes, labs.restype = [ctypes.c_long], ctypes.c_long

        def ctypes_only():
            for _ in range(n):
                labs(-1)

        for key, fn in (("ctypes_call_into_libc", ctypes_only), ("raw_ctypes_fmi2DoStep", raw_step),
                        ("raw_ctypes_fmi2GetReal_1", raw_get), ("raw_ctypes_fmi2GetInteger_1", raw_get_int),
                        ("raw_ctypes_fmi2SetReal_1", raw_set), ("fmpy_api_doStep", api_step),
                        ("fmpy_api_getReal_1", api_get)):
            out[key] = _best(fn, repeats) / n * 1e6
        fmu.terminate()
    finally:
        try:
            fmu.freeInstance()
        finally:
            shutil.rmtree(unzip, ignore_errors=True)
    out["calls_per_sample"] = n
    return out


def _share_env(on: bool):
    """Context: instances made inside it share their values with the launcher iff ``on``."""
    return environment(ENV_NO_SHARE, None if on else "1")


def ours_raw_calls(n: int = 20000, repeats: int = 5) -> Dict:
    """µs per raw ctypes call into our AuvDynamics FMU (the master's calls of one
    50 Hz tick: fmi2SetReal of the 3 inputs, fmi2DoStep, fmi2GetReal of the 10
    outputs), on two instances side by side: one whose launcher answers get/set
    from the values the slave shares (``shared``), one made with
    ``TFCOSIM_FMU_NO_SHARE=1`` (``python``: every call enters pythonfmu's
    runtime and the slave). The samples alternate between the two; each
    instance's outputs must be the same after the same calls."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from tfcosim.build import launcher
    from tfcosim.build.builder import build_fmu
    if launcher.unavailable():
        return {"unavailable": launcher.unavailable()}
    tmp = Path(tempfile.mkdtemp(prefix="tfcosim_micro_ours_"))
    inst = {}
    try:
        path = build_fmu("AuvDynamics", tmp)
        md = read_model_description(str(path), validate=False)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        unzip = extract(str(path), unzipdir=str(tmp / "x"))
        for key, on in (("shared", True), ("python", False)):
            f = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier="AuvDynamics", instanceName=key)
            with _share_env(on):
                f.instantiate()
            inst[key] = f
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
            f.exitInitializationMode()
        ins = [vr[k] for k in ("delta_s", "delta_r", "tau_u")]
        outs = [vr[k] for k in ("x", "y", "z", "theta", "psi", "u", "v", "w", "q", "r")]
        vr_in, vr_out = (ctypes.c_uint * 3)(*ins), (ctypes.c_uint * 10)(*outs)
        u, y = (ctypes.c_double * 3)(0.01, 0.0, 50.0), (ctypes.c_double * 10)()
        t = {k: [0.0] for k in inst}

        def sampler(key, op):
            f = inst[key]
            h, dll = f.component, f.dll
            get_real, set_real, do_step = dll.fmi2GetReal, dll.fmi2SetReal, dll.fmi2DoStep

            def get():
                for _ in range(n):
                    get_real(h, vr_out, 10, y)

            def set_():
                for _ in range(n):
                    set_real(h, vr_in, 3, u)

            def tick():
                tt = t[key][0]
                for _ in range(m):
                    set_real(h, vr_in, 3, u)
                    do_step(h, tt, BASE, 1)
                    get_real(h, vr_out, 10, y)
                    tt += BASE
                t[key][0] = tt
            return {"fmi2GetReal_10": get, "fmi2SetReal_3": set_, "tick_set_step_get": tick}[op]

        m = max(n // 20, 10)                       # ticks per sample: a step costs ~20 gets
        res: Dict[str, Dict[str, float]] = {k: {} for k in inst}
        for op, count in (("fmi2GetReal_10", n), ("fmi2SetReal_3", n), ("tick_set_step_get", m)):
            best = {k: float("inf") for k in inst}
            for _ in range(repeats):
                for k in inst:                     # alternate: drift hits both alike
                    best[k] = min(best[k], _best(sampler(k, op), 1))
            for k in inst:
                res[k][op] = best[k] / count * 1e6
        # the same calls in the same order on both: the same state, bit for bit
        got = {}
        for k, f in inst.items():
            f.dll.fmi2GetReal(f.component, vr_out, 10, y)
            got[k] = list(y)
        if got["shared"] != got["python"] or t["shared"] != t["python"]:
            raise RuntimeError("shared and Python instances differ after the same calls")
        res["ratio_shared_to_python"] = {op: res["shared"][op] / res["python"][op] for op in res["shared"]}
        res["calls_per_sample"] = {"get_set": n, "ticks": m}
        return res
    finally:
        for f in inst.values():
            try:
                f.terminate()
                f.freeInstance()
            except Exception:  # noqa: BLE001 - report the measurement, not the teardown
                pass
        shutil.rmtree(tmp, ignore_errors=True)


def run_micro(fmus: Optional[Dict[str, Path]] = None, tiny: bool = False,
              engines=("fmpy-master", "libcosim", "ecos")) -> Dict:
    """µs per tick for two trivial FMUs at 50 Hz, and raw FMI call costs.

    ``fmus``: the mocks from :func:`build_mocks` (built here if None)."""
    if fmus is None and not MOCKS.is_dir():
        return {"unavailable": f"mock FMU sources not found in {MOCKS} (run from a source checkout)"}
    n1, n2, repeats = (50, 550, 1) if tiny else (500, 10500, 5)
    tmp = Path(tempfile.mkdtemp(prefix="tfcosim_micro_"))
    res: Dict[str, Optional[Dict]] = {"fmus": "tests/tfcosim/mocks/mock_clock.py -> mock_probe.py (t_out -> u)",
                                      "rate_hz": 1 / BASE, "ticks": [n1, n2], "repeats": repeats}
    try:
        if fmus is None:
            fmus = build_mocks(tmp)
        desc = _system(fmus)
        rows = {}
        for key, fn in (("fmpy-master", lambda: _master(desc, n1, n2, repeats)),
                        ("fmpy-master-python-loop", lambda: _master(desc, n1, n2, repeats, "python")),
                        ("libcosim", lambda: _libcosim(fmus, n1, n2, repeats)),
                        ("ecos", lambda: _ecos(fmus, n1, n2, repeats))):
            if key.replace("-python-loop", "") not in engines:
                continue
            try:
                rows[key] = fn()
            except ImportError as e:
                rows[key] = {"unavailable": f"cannot import: {e}"}
            except Exception as e:  # noqa: BLE001 - report, never abort the whole benchmark
                rows[key] = {"unavailable": f"{type(e).__name__}: {e}"}
        res["per_tick"] = rows
        res["raw_calls_us"] = _raw_calls(fmus["mock_probe"], 2000 if tiny else 50000, repeats)
        try:
            res["ours_calls_us"] = ours_raw_calls(1000 if tiny else 20000, 1 if tiny else repeats)
        except Exception as e:  # noqa: BLE001 - report, never abort the whole benchmark
            res["ours_calls_us"] = {"unavailable": f"{type(e).__name__}: {e}"}
        raw = res["raw_calls_us"]
        m, mp = rows.get("fmpy-master") or {}, rows.get("fmpy-master-python-loop") or {}
        if "us_per_tick" in m:
            fmi = (2 * raw["raw_ctypes_fmi2DoStep"] + 2 * raw["raw_ctypes_fmi2GetReal_1"]
                   + 2 * raw["raw_ctypes_fmi2GetInteger_1"] + raw["raw_ctypes_fmi2SetReal_1"])
            ffi = 7 * raw["ctypes_call_into_libc"]
            # the C loop pays no ctypes call per FMI call: the master's own cost is what is
            # left after the FMUs' (pythonfmu + body); the Python loop pays the ctypes calls
            res["fmpy_master_split_us_per_tick"] = {
                "tick_loop": m.get("tick_loop"),
                "fmi_calls_as_raw_ctypes": fmi, "of_which_ctypes_ffi": ffi,
                "of_which_pythonfmu_and_fmu_body": fmi - ffi,
                "master_own": m["us_per_tick"] - (fmi - ffi if m.get("tick_loop") == "c" else fmi),
                "master_own_python_loop": mp["us_per_tick"] - fmi if "us_per_tick" in mp else None}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return res


# ------------------------------------------------------------ components
#: Rows of :func:`run_components`: key -> (component, extractor overrides, label)
COMPONENT_CALLS = {
    "vehicle.step": ("vehicle", None, "AuvDynamics.step (RK4, one 0.02 s step)"),
    "controller.update": ("controller", None, "BacksteppingController.update"),
    "sounders.measure": ("sounders", None, "SounderArray.measure (3 ray casts)"),
    "extractor.update": ("extractor", None, "TerrainExtractor.update, the mission's parameters"),
    "extractor.update[method=0]": ("extractor", {"method": 0},
                                   "TerrainExtractor.update, the paper's method with the mission's gate"),
}


def _record(params, stop: float):
    """Every component's call arguments, in call order, from one reference
    run (the schedule of ``tfcosim.engines.reference_loop``): component -> (list of
    positional tuples, list of keyword dicts, list of outputs)."""
    from tfcosim.engines.reference_loop import COMPONENTS, DEFAULT_RATIOS, build_system
    base = BASE
    n_steps = int(round(stop / base))
    rv, rs, re_, rc = (DEFAULT_RATIOS[c] for c in COMPONENTS)
    veh, snd, ext, ctl, _ = build_system(params)
    rec = {c: ([], [], []) for c in COMPONENTS}

    def call(comp, fn, args, kw):
        out = fn(*args, **kw)
        a, k, o = rec[comp]
        a.append(args)
        k.append(kw)
        o.append(tuple(out))
        return out

    yv = veh.outputs()
    ys = call("sounders", snd.measure, (yv.x, yv.y, yv.z, yv.theta, yv.psi), {})
    ye = call("extractor", ext.update, (ys.d1, ys.d2, ys.d3, ys.valid1, ys.valid2, ys.valid3, yv.z, yv.theta,
                                        yv.u), {"dt": 0.0, "x": yv.x, "y": yv.y, "psi": yv.psi})
    yc = call("controller", ctl.update, (ye.z_d, yv.z, yv.theta, yv.q, yv.u, yv.w, yv.x, yv.y, yv.psi, yv.r),
              {"z_d_rate": ye.z_d_rate})
    for n in range(n_steps):
        k = n + 1
        if k % rv == 0:
            yv = call("vehicle", veh.step, (rv * base, yc.delta_s, yc.delta_r, yc.tau_u), {})
        if k % rs == 0:
            ys = call("sounders", snd.measure, (yv.x, yv.y, yv.z, yv.theta, yv.psi), {})
        if k % re_ == 0:
            ye = call("extractor", ext.update, (ys.d1, ys.d2, ys.d3, ys.valid1, ys.valid2, ys.valid3, yv.z,
                                                yv.theta, yv.u),
                      {"dt": re_ * base, "x": yv.x, "y": yv.y, "psi": yv.psi})
        if k % rc == 0:
            yc = call("controller", ctl.update, (ye.z_d, yv.z, yv.theta, yv.q, yv.u, yv.w, yv.x, yv.y, yv.psi,
                                                 yv.r), {"z_d_rate": ye.z_d_rate, "dt": rc * base})
    return rec


def _replay_us(make, method: str, args, kws, outs, repeats: int) -> Dict[str, float]:
    """Best µs per call of ``getattr(make(), method)`` over the recorded
    calls; raises if a replayed output differs from the recorded one."""
    best = float("inf")
    for _ in range(repeats):
        fn = getattr(make(), method)
        got = []
        keep = got.append
        t0 = time.perf_counter()
        for a, k in zip(args, kws):
            keep(fn(*a, **k))
        best = min(best, time.perf_counter() - t0)
        if [tuple(g) for g in got] != outs:
            raise RuntimeError(f"replayed {method} differs from the recorded run")
    return {"us_per_call": best / len(args) * 1e6, "calls": len(args)}


def run_components(params=None, stop: float = TABLE3_FULL_STOP_S, repeats: int = 5, tiny: bool = False) -> Dict:
    """µs per call of each physics component on the mission's inputs.

    ``params``: per-component parameter mappings as
    :func:`tfcosim.engines.reference_loop.build_system` takes them (the SSP's, from
    :func:`tfcosim.engines.reference_loop.params_from_description`); ``None`` = the
    components' defaults. ``tiny``: at most 20 s simulated, one repeat."""
    from tfcosim.engines.reference_loop import build_system
    if tiny:
        stop, repeats = min(stop, 20.0), 1
    params = {c: dict(v) for c, v in (params or {}).items()}
    rows: Dict[str, Dict] = {}
    for key, (comp, ext_over, label) in COMPONENT_CALLS.items():
        p = {c: dict(v) for c, v in params.items()}
        if ext_over:
            p.setdefault("extractor", {}).update(ext_over)
        rec = _record(p, stop)
        method = key.split(".")[1].split("[")[0]
        args, kws, outs = rec[comp]

        def make(p=p, comp=comp):
            return getattr(build_system(p), comp)
        row = {"label": label}
        row.update(_replay_us(make, method, args, kws, outs, repeats))
        row["us_per_simulated_s"] = row["us_per_call"] * row["calls"] / stop
        with python_physics():             # the same calls on the Python sources (no compiled copies)
            row["python_us_per_call"] = _replay_us(make, method, args, kws, outs, repeats)["us_per_call"]
        rows[key] = row
    return {"stop_time_s": stop, "repeats": repeats, "rows": rows}
