"""The CoFmuPy row of the benchmark: CoFmuPy 1.0's Coordinator on a JSON
config built from the SSP, with the smallest compatibility patches it needs
to run our FMUs (each switchable, probed to show what fails without it)."""
from __future__ import annotations

import contextlib
import io
import json
import shutil
import time

from .rowbase import FINAL_VARIABLES, Engine, Trial, Unavailable, err as _err

__all__ = ["CofmupyEngine", "COFMUPY_INSTALL"]

COFMUPY_INSTALL = ("pip install --no-deps cofmupy==1.0.0 && "
                   "pip install pandas networkx plotly scipy confluent-kafka matplotlib")


class _CofmupyPatch:
    """The smallest changes that let CoFmuPy 1.0.0 run our FMUs, each
    switchable so the probe can show what fails without it:

    ``fmpy``  fmpy >= 0.3.2x returns ``DefaultExperiment.stepSize`` as text and
              CoFmuPy (which pins fmpy 0.3.20) takes ``np.min`` of them;
    ``set``   ``Fmu2Handler._set_variable`` calls ``fmi2SetReal`` for every
              variable, also Integer / Boolean / String parameters;
    ``get``   ``Fmu2Handler.step`` writes every connected input with
              ``fmi2SetReal`` and reads every output with ``fmi2GetReal``, also
              our Boolean and Integer ones; the patch sets inputs through the
              typed ``_set_variable`` and reads outputs with CoFmuPy's own typed
              ``get_variable`` (one FMI call per variable, as before).

    Every FMU slave CoFmuPy creates is recorded so it can be freed and its
    unzip folder removed afterwards (CoFmuPy itself never frees them).
    """

    def __init__(self, fmpy=True, set_=True, get=True):
        self.fmpy, self.set_, self.get = fmpy, set_, get
        self.slaves = []

    def __enter__(self):
        import cofmupy.wrappers as W
        self.W = W
        self.saved = {"read_model_description": W.read_model_description, "FMU2Slave": W.FMU2Slave,
                      "_set_variable": W.Fmu2Handler._set_variable, "step": W.Fmu2Handler.step}
        slaves = self.slaves
        base = self.saved["FMU2Slave"]

        class FMU2SlaveTracked(base):   # fmpy picks the FMI version from the class name prefix
            def __init__(self, **kw):
                super().__init__(**kw)
                slaves.append(self)

        W.FMU2Slave = FMU2SlaveTracked
        if self.fmpy:
            rmd = self.saved["read_model_description"]

            def read_model_description(*a, **kw):
                md = rmd(*a, **kw)
                de = md.defaultExperiment
                if de is not None and isinstance(de.stepSize, str):
                    de.stepSize = float(de.stepSize)
                return md
            W.read_model_description = read_model_description
        if self.set_:
            def _set_variable(self, name, value):
                var = self.var_name2attr[name]
                kind = "Integer" if var.type == "Enumeration" else var.type
                getattr(self.fmu, "set" + kind)([var.valueReference], value)
            W.Fmu2Handler._set_variable = _set_variable
        if self.get:
            def step(self, current_time, step_size, input_dict):
                for name, value in input_dict.items():
                    self._set_variable(name, value)
                self.fmu.doStep(currentCommunicationPoint=current_time, communicationStepSize=step_size)
                return {name: self.get_variable(name) for name in self.get_output_names()}
            W.Fmu2Handler.step = step
        return self

    def __exit__(self, *exc):
        W = self.W
        W.read_model_description = self.saved["read_model_description"]
        W.FMU2Slave = self.saved["FMU2Slave"]
        W.Fmu2Handler._set_variable = self.saved["_set_variable"]
        W.Fmu2Handler.step = self.saved["step"]

    def free(self):
        for s in self.slaves:
            if getattr(s, "component", None):      # instantiated
                for fn in (s.terminate, s.freeInstance):
                    try:
                        fn()
                    except Exception:  # noqa: BLE001 - an instance in error state may refuse
                        pass
            shutil.rmtree(getattr(s, "unzipDirectory", "") or "/nonexistent", ignore_errors=True)
        self.slaves.clear()


class CofmupyEngine(Engine):
    key = "cofmupy"
    label = "CoFmuPy 1.0 Coordinator (JSON config from the SSP)"
    schedule = ("gauss_seidel, one step size for all FMUs (CoFmuPy has no per-FMU step): "
                "everything at 0.02 s")

    def prepare(self, ctx):
        try:
            import cofmupy
            from cofmupy import Coordinator
        except Exception as e:  # noqa: BLE001 - e.g. a missing dependency of its Coordinator
            raise Unavailable(f"cannot import cofmupy: {_err(e)} (install: {COFMUPY_INSTALL})") from None
        self._Coordinator = Coordinator
        self.info["version"] = getattr(cofmupy, "__version__", None)
        desc = ctx.desc
        fmus = []
        for c in desc.components:
            init = {v: val for (comp, v), val in desc.parameters.items() if comp == c.name}
            fmus.append({"id": c.name, "path": str(desc.component_path(c.name)), "initialization": init})
        conns = [{"source": {"id": cn.start_element, "variable": cn.start_connector},
                  "target": [{"id": cn.end_element, "variable": cn.end_connector}]}
                 for cn in desc.connections]
        cfg = {"fmus": fmus, "connections": conns, "cosim_method": "gauss_seidel", "iterative": False,
               "data_storages": []}
        self.config_path = ctx.work / "cofmupy_config.json"
        self.config_path.write_text(json.dumps(cfg, indent=1))
        self.info["config"] = str(self.config_path)
        # what fails without each patch, tried one after the other
        probes = {}
        for name, patch in (("unpatched", _CofmupyPatch(False, False, False)),
                            ("fmpy_shim_only", _CofmupyPatch(True, False, False)),
                            ("fmpy_shim_and_typed_set", _CofmupyPatch(True, True, False))):
            with patch, contextlib.redirect_stdout(io.StringIO()):
                try:
                    co = Coordinator()
                    co.start(str(self.config_path))
                    co.do_step(ctx.base)
                    probes[name] = "ran one step"
                except Exception as e:  # noqa: BLE001
                    probes[name] = _err(e)
            patch.free()
        self.info["probe_without_patches"] = probes
        self.notes.append("runs with three small compatibility patches (see _CofmupyPatch): stepSize "
                          "text->float for fmpy>=0.3.2x, typed fmi2Set* for Integer/String parameters, "
                          "typed fmi2Set*/fmi2Get* for Boolean/Integer inputs and outputs in step; without them: "
                          + "; ".join(f"{k}: {v}" for k, v in probes.items()))
        self.notes.append("every input starts at 0 (CoFmuPy's init_simulation sets inputs to 0 and does not "
                          "exchange initial outputs)")
        self.notes.append(f"not a declared dependency (it pins pythonfmu==0.6.3): {COFMUPY_INSTALL}")

    def run(self, ctx):
        patch = _CofmupyPatch()
        t0 = time.perf_counter()
        with patch:
            with contextlib.redirect_stdout(io.StringIO()):
                co = self._Coordinator()
                co.start(str(self.config_path))
            t1 = time.perf_counter()
            step, h = co.do_step, ctx.base
            for _ in range(ctx.n_ticks):
                step(h)
            t2 = time.perf_counter()
            res = co.get_results()
            final = {k: float(res[tuple(k.split("."))][-1]) for k in FINAL_VARIABLES}
            t_end = float(co.master.current_time)
            order = co.graph_engine.sequence_order
        self.info["sequence_order"] = order
        return Trial(final, t_end, len(res["time"]), {"start_s": t1 - t0, "steps_s": t2 - t1},
                     cleanup=patch.free)
