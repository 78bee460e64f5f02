"""The Table 3 mission through every engine we can compare against.

Each engine is prepared once (imports, probes of what it can do, configs
built from the SSP) and then run end to end as often as asked: load and
initialise the system, simulate a fixed stop time, read the final vehicle
state, free. The harness in :mod:`benchmarks.run` times ``Engine.run`` and
checks every trajectory against the reference loop, so no row can time a
no-op.

Rows and what they run (a row that cannot run our multirate schedule runs
its best honest configuration and says so in ``schedule``):

``reference``           in-process loop on ``components/`` (no FMI)
``fmpy-master``         tfcosim.engines' fmpy engine (:class:`tfcosim.cosim.master.Master`),
                        gauss-seidel, 50 Hz / 2 Hz
``fmpy-master-pyticks`` the same master with its Python tick loop (``TFCOSIM_PYTHON_TICKS=1``):
                        what the C tick loop saves
``fmpy-master-jacobi``  same, jacobi: the schedule libcosim and Ecos run
``reference-single``    the reference loop with every component at 50 Hz
                        (the physics cost of the single-rate rows below)
``reference-python``    the reference loop with ``TFCOSIM_PURE_PYTHON=1``: the physics
                        as Python source, as where no C compiler is available
``fmpy-master-python``  the fmpy master with ``TFCOSIM_PURE_PYTHON=1`` (the FMUs'
                        physics as Python source)
``fmpy-master-single``  the master with every FMU at 50 Hz: the schedule
                        CoFmuPy and ``simulate_ssp`` run
``libcosim``            tfcosim.engines' libcosim engine (libcosim on the SSP, StepSizeHints
                        50 Hz / 2 Hz, every output read back each step)
``libcosim-bare``       libcosimpy simulate_until, no recording (libcosim's best case)
``ecos``                tfcosim.engines' Ecos engine (Ecos on the SSP, StepSizeHints)
``ecos-bare``           ecospy step(n), no recording (Ecos's best case)
``cofmupy``             CoFmuPy 1.0 Coordinator from a JSON config built
                        from the SSP (one step size for all FMUs)
``fmpy-simulate-ssp``   ``fmpy.ssp.simulate_ssp`` (one step size, jacobi)
"""
from __future__ import annotations

import contextlib
import os
import time
from typing import List

from tfcosim.util.errors import BadInput

from .cofmupy_row import CofmupyEngine
from .rowbase import FINAL_VARIABLES, Context, Engine, RunFailed, Trial, Unavailable, err as _err, python_physics

__all__ = ["Context", "Trial", "Unavailable", "RunFailed", "Engine", "make_engines", "ENGINE_KEYS",
           "FINAL_VARIABLES"]

# --------------------------------------------------------------- (a) reference
class ReferenceEngine(Engine):
    key = "reference"
    label = "in-process reference loop (components/, no FMI)"
    schedule = "gauss-seidel, vehicle+controller 50 Hz, sounders+extractor 2 Hz"

    def __init__(self, single_rate=False, pure_python=False):
        super().__init__()
        self.single_rate, self.pure_python = single_rate, pure_python
        if single_rate:
            self.key = "reference-single"
            self.label = "in-process reference loop, every component at 0.02 s"
            self.schedule = "gauss-seidel, everything at 50 Hz: the physics cost of the single-rate rows"
        if pure_python:
            self.key = "reference-python"
            self.label = "in-process reference loop, physics as Python source (TFCOSIM_PURE_PYTHON=1)"

    def prepare(self, ctx):
        from tfcosim.engines.reference_loop import COMPONENTS, run_reference
        self._run = run_reference
        self._ratios = {c: 1 for c in COMPONENTS} if self.single_rate else None

    def run(self, ctx):
        with python_physics(self.pure_python):
            time_, data, _ = self._run(ctx.params, ctx.stop, self._ratios)
        return Trial({k: float(data[k][-1]) for k in FINAL_VARIABLES}, float(time_[-1]), len(time_) - 1)


# ------------------------------------------------------------- (b) fmpy master
@contextlib.contextmanager
def _python_ticks(on: bool):
    """The master's Python tick loop instead of its C loop (``TFCOSIM_PYTHON_TICKS=1``) while on."""
    from tfcosim.cosim.tickloop import ENV_PYTHON_TICKS
    old = os.environ.get(ENV_PYTHON_TICKS)
    if on:
        os.environ[ENV_PYTHON_TICKS] = "1"
    try:
        yield
    finally:
        if on:
            if old is None:
                os.environ.pop(ENV_PYTHON_TICKS, None)
            else:
                os.environ[ENV_PYTHON_TICKS] = old


class MasterEngine(Engine):
    def __init__(self, key, label, schedule, coupling="gauss-seidel", single_rate=False, pure_python=False,
                 python_ticks=False):
        super().__init__()
        self.key, self.label, self.schedule = key, label, schedule
        self.coupling, self.single_rate, self.pure_python = coupling, single_rate, pure_python
        self.python_ticks = python_ticks

    def prepare(self, ctx):
        from tfcosim.engines import get_engine
        self._engine = get_engine("fmpy")
        self._steps = {c.name: ctx.base for c in ctx.desc.components} if self.single_rate else None

    def run(self, ctx):
        with python_physics(self.pure_python), _python_ticks(self.python_ticks):
            out = self._engine.run(ctx.desc, None, self._steps, ctx.stop, coupling=self.coupling)
        if out.status != "ok":
            raise RunFailed(f"status {out.status}: {out.reason}")
        return Trial({k: float(out.data[k][-1]) for k in FINAL_VARIABLES}, float(out.t_end),
                     len(out.time) - 1, {"instantiate_to_free_s": out.wall_time_s})


# ---------------------------------------------------------------- (c) libcosim
def _changes(values) -> List[int]:
    """1-based indices at which a sequence of samples changed value."""
    return [i + 1 for i in range(len(values)) if i == 0 or values[i] != values[i - 1]]


def _via_engines(name):
    """The engine ``name`` of :mod:`tfcosim.engines` (its ``run``) if it can run here, else (None, reason)."""
    try:
        from tfcosim.engines import get_engine
        eng = get_engine(name)
    except Exception as e:  # noqa: BLE001 - any failure -> the engine's library driven directly
        return None, _err(e)
    why = eng.unavailable()
    return (None, why) if why else (eng.run, "")


def _outcome_trial(out, phases_from_info=()) -> Trial:
    if out.status != "ok":
        raise RunFailed(f"status {out.status}: {out.reason}")
    info = getattr(out, "engine_info", None) or {}
    phases = {k: float(info[k]) for k in phases_from_info if isinstance(info.get(k), (int, float))}
    return Trial({k: float(out.data[k][-1]) for k in FINAL_VARIABLES}, float(out.t_end), len(out.time) - 1, phases)


class LibcosimEngine(Engine):
    """``libcosim``: through :func:`tfcosim.engines.run_libcosim` (what
    ``tfcosim run --engine libcosim`` does: every output read back after every
    step, the same result as our master). ``libcosim-bare``: libcosimpy's own
    ``simulate_until`` with a last-value observer only, libcosim's best case."""

    schedule = "jacobi (libcosim fixed-step), multirate 0.02 / 0.5 s from the SSP's StepSizeHints"

    def __init__(self, bare=False):
        super().__init__()
        self.bare = bare
        self.key = "libcosim-bare" if bare else "libcosim"
        self.label = ("libcosimpy simulate_until on the packed SSP, last-value observer only (no recording)"
                      if bare else "libcosim via tfcosim.engines.run_libcosim (records every output every step)")

    def prepare(self, ctx):
        try:
            from libcosimpy.CosimExecution import CosimExecution
            from libcosimpy.CosimObserver import CosimObserver
            from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        except Exception as e:  # noqa: BLE001 - any import failure makes the row unavailable
            raise Unavailable(f"cannot import libcosimpy: {_err(e)}") from None
        log_output_level(CosimLogLevel.ERROR)
        self._Exec, self._Obs = CosimExecution, CosimObserver
        self._via = None
        if not self.bare:
            self._via, why = _via_engines("libcosim")
            if self._via is None:
                self.label = "libcosimpy on the packed SSP, driven directly (last-value observer, no recording)"
                self.notes.append(f"tfcosim.engines.run_libcosim not usable ({why}): libcosimpy driven directly")
            return
        # probe: is the 2 Hz component really decimated? (at 50 Hz the sounder
        # reading changes every step because the vehicle moves)
        ex = CosimExecution.from_ssp_file(str(ctx.ssp_path))
        obs = CosimObserver.create_last_value()
        ex.add_observer(obs)
        s = ex.slave_index_from_instance_name("sounders")
        ref = {v.name.decode(): v.reference for v in ex.slave_variables(s)}["d2"]
        seen = []
        for _ in range(30):
            ex.step(1)
            seen.append(obs.last_real_values(s, [ref])[0])
        ch = _changes(seen)
        self.info["multirate_probe"] = {"sounders.d2_changed_at_steps_1_to_30": ch,
                                        "multirate": len(ch) <= 3}
        del obs, ex

    def run(self, ctx):
        if self._via is not None:
            out = self._via(ctx.desc, {}, {}, ctx.stop, out_dir=ctx.work / "libcosim_out")
            self.info["engine_info"] = getattr(out, "engine_info", None)
            return _outcome_trial(out, ("stepping_wall_s", "recording_wall_s"))
        t0 = time.perf_counter()
        ex = self._Exec.from_ssp_file(str(ctx.ssp_path))
        obs = self._Obs.create_last_value()
        ex.add_observer(obs)
        v = ex.slave_index_from_instance_name("vehicle")
        refs = {x.name.decode(): x.reference for x in ex.slave_variables(v)}
        t1 = time.perf_counter()
        if not ex.simulate_until(int(round(ctx.stop * 1e9))):
            from libcosimpy._internal import get_last_error_message
            raise RunFailed(f"simulate_until failed: {get_last_error_message()}")
        t2 = time.perf_counter()
        vals = obs.last_real_values(v, [refs[k.split(".")[1]] for k in FINAL_VARIABLES])
        t_end = ex.status().current_time / 1e9
        del obs, ex
        return Trial(dict(zip(FINAL_VARIABLES, map(float, vals))), t_end, int(round(t_end / ctx.base)),
                     {"load_s": t1 - t0, "simulate_s": t2 - t1})


# -------------------------------------------------------------------- (d) Ecos
class EcosEngine(Engine):
    """``ecos``: through :func:`tfcosim.engines.run_ecos` (every output read
    back after every step). ``ecos-bare``: ecospy's ``step(n)`` on the packed
    SSP, final values only, Ecos's best case."""

    schedule = ("jacobi, every connection transferred after every tick (Ecos fixed-step), multirate "
                "0.02 / 0.5 s from the SSP's StepSizeHints")

    def __init__(self, bare=False):
        super().__init__()
        self.bare = bare
        self.key = "ecos-bare" if bare else "ecos"
        self.label = ("ecospy step(n) on the packed SSP, final values only (no recording)" if bare
                      else "Ecos via tfcosim.engines.run_ecos (records every output every step)")

    def prepare(self, ctx):
        try:
            from ecospy import EcosLib, EcosSimulation
        except Exception as e:  # noqa: BLE001
            raise Unavailable(f"cannot import ecospy: {_err(e)}") from None
        self._Sim = EcosSimulation
        self._via = None
        try:
            self.info["ecos_library"] = repr(EcosLib.version())
        except Exception:  # noqa: BLE001
            pass
        if not self.bare:
            self._via, why = _via_engines("ecos")
            if self._via is None:
                self.label = "ecospy step(n) on the packed SSP, driven directly (final values only)"
                self.notes.append(f"tfcosim.engines.run_ecos not usable ({why}): ecospy driven directly")
            return
        self.notes.append("Ecos applies the SSD's ParameterBindings only when init() is given the set "
                          "name: init(parameter_set='default'); without it the vehicle starts at the "
                          "FMU defaults (x0 = 0)")
        sim = EcosSimulation(ssp_path=str(ctx.ssp_path), step_size=ctx.base)
        try:
            sim.init(parameter_set="default")
            seen = []
            for _ in range(30):
                sim.step(1)
                seen.append(sim.get_real("sounders::d2"))
            ch = _changes(seen)
            self.info["multirate_probe"] = {"sounders.d2_changed_at_steps_1_to_30": ch,
                                            "multirate": len(ch) <= 3}
            sim.terminate()
        finally:
            sim.free()

    def run(self, ctx):
        if self._via is not None:
            out = self._via(ctx.desc, {}, {}, ctx.stop, out_dir=ctx.work / "ecos_out")
            self.info["engine_info"] = getattr(out, "engine_info", None)
            return _outcome_trial(out, ("stepping_wall_s", "recording_wall_s"))
        t0 = time.perf_counter()
        sim = self._Sim(ssp_path=str(ctx.ssp_path), step_size=ctx.base)
        try:
            if not sim.init(parameter_set="default"):
                raise RunFailed("ecos_simulation_init failed")
            t1 = time.perf_counter()
            sim.step(ctx.n_ticks)
            t2 = time.perf_counter()
            final = {k: float(sim.get_real(k.replace(".", "::"))) for k in FINAL_VARIABLES}
            t_end = sim.get_time()
            sim.terminate()
        finally:
            sim.free()
        return Trial(final, t_end, int(round(t_end / ctx.base)), {"load_init_s": t1 - t0, "step_s": t2 - t1})


# ------------------------------------------------------ (f) fmpy.ssp.simulate_ssp
class SimulateSspEngine(Engine):
    key = "fmpy-simulate-ssp"
    label = "fmpy.ssp.simulate_ssp on the packed SSP"
    schedule = "jacobi, one step size for all FMUs (simulate_ssp has no per-FMU step): everything at 0.02 s"

    def prepare(self, ctx):
        try:
            from fmpy.ssp.simulation import simulate_ssp
            from fmpy.ssp.ssd import Parameter, ParameterSet
        except Exception as e:  # noqa: BLE001
            raise Unavailable(f"cannot import fmpy.ssp: {_err(e)}") from None
        from fmpy import read_model_description
        self._sim = simulate_ssp
        ps = ParameterSet(name="bench")
        skipped = []
        for (comp, var), val in ctx.desc.parameters.items():
            if isinstance(val, str):
                md = read_model_description(str(ctx.desc.component_path(comp)), validate=False)
                start = next((v.start for v in md.modelVariables if v.name == var), None)
                skipped.append(f"{comp}.{var}={val!r} (FMU default {start!r})")
                continue
            p = Parameter(name=f"{comp}.{var}")
            p.value = val
            ps.parameters.append(p)
        self._ps = ps
        # probe: simulate_ssp parses the SSD's ParameterBindings but never applies them
        r = simulate_ssp(str(ctx.ssp_path), stop_time=ctx.base, step_size=ctx.base)
        x0 = ctx.desc.parameters.get(("vehicle", "x0"))
        self.info["bindings_applied_by_simulate_ssp"] = bool(abs(float(r["vehicle.x"][-1]) - float(x0)) < 1.0)
        self.notes.append("simulate_ssp reads the SSD's ParameterBindings but does not apply them "
                          f"(one step without a parameter set ends at vehicle.x = {float(r['vehicle.x'][-1]):.3f} m, "
                          f"bound x0 = {x0} m): the bound values are passed as an explicit ParameterSet")
        if skipped:
            self.notes.append("String parameters skipped (simulate_ssp's set_value has no String): "
                              + ", ".join(skipped))
        self.notes.append("inputs start at 0.0 (simulate_ssp does not exchange initial outputs) and "
                          "time advances by t += step_size")

    def run(self, ctx):
        r = self._sim(str(ctx.ssp_path), start_time=0.0, stop_time=ctx.stop, step_size=ctx.base,
                      parameter_set=self._ps)
        final = {k: float(r[k][-1]) for k in FINAL_VARIABLES}
        # a row holds the time at the start of the step and the values after it
        return Trial(final, float(r["time"][-1]) + ctx.base, len(r))


ENGINE_KEYS = ("reference", "fmpy-master", "fmpy-master-pyticks", "fmpy-master-jacobi", "reference-single", "fmpy-master-single",
               "reference-python", "fmpy-master-python", "libcosim", "libcosim-bare", "ecos", "ecos-bare", "cofmupy", "fmpy-simulate-ssp")


def make_engines(keys=None) -> List[Engine]:
    all_ = [
        ReferenceEngine(),
        MasterEngine("fmpy-master", "tfcosim.cosim.master.Master (fmpy, raw ctypes)",
                     "gauss-seidel, vehicle+controller 50 Hz, sounders+extractor 2 Hz"),
        MasterEngine("fmpy-master-pyticks", "tfcosim.cosim.master.Master, its Python tick loop",
                     "gauss-seidel, 50 Hz / 2 Hz, TFCOSIM_PYTHON_TICKS=1", python_ticks=True),
        MasterEngine("fmpy-master-jacobi", "tfcosim.cosim.master.Master, --coupling jacobi",
                     "jacobi, 50 Hz / 2 Hz: the schedule libcosim and Ecos run", coupling="jacobi"),
        ReferenceEngine(single_rate=True),
        MasterEngine("fmpy-master-single", "tfcosim.cosim.master.Master, every FMU at 0.02 s",
                     "gauss-seidel, everything at 50 Hz: the rate CoFmuPy and simulate_ssp run",
                     single_rate=True),
        ReferenceEngine(pure_python=True),
        MasterEngine("fmpy-master-python", "tfcosim.cosim.master.Master, FMU physics as Python source",
                     "gauss-seidel, 50 Hz / 2 Hz, TFCOSIM_PURE_PYTHON=1", pure_python=True),
        LibcosimEngine(),
        LibcosimEngine(bare=True),
        EcosEngine(),
        EcosEngine(bare=True),
        CofmupyEngine(),
        SimulateSspEngine(),
    ]
    if keys is None:
        return all_
    unknown = set(keys) - set(ENGINE_KEYS)
    if unknown:
        raise BadInput(f"--engines: unknown engine(s) {', '.join(sorted(unknown))}; "
                         f"choose from {', '.join(ENGINE_KEYS)}")
    return [e for e in all_ if e.key in keys]
