"""Helpers for the FMU tests: an fmpy-driven FMU instance with a log capture."""
from __future__ import annotations


from fmpy import calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

FMI2_OK, FMI2_WARNING, FMI2_DISCARD, FMI2_ERROR, FMI2_FATAL = range(5)


class Fmu:
    """One FMU instance driven through fmpy's FMU2Slave (the real C API).

    The instance is left in Initialization Mode after construction; values
    are set and read by variable name.
    """

    def __init__(self, unzipdir: str, md, instance_name: str = "instance", logging: bool = True):
        self.md = md
        self.vars = {v.name: v for v in md.modelVariables}
        self.messages = []            # (status, category, text)
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = cb          # keep the ctypes callbacks alive
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        self.fmu.instantiate(callbacks=cb, loggingOn=logging)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.closed = False

    def _log(self, env, name, status, category, message):
        self.messages.append((status, (category or b"").decode(), message.decode()))

    def error_text(self) -> str:
        return "\n".join(m for s, _, m in self.messages if s >= FMI2_ERROR)

    # values by name ---------------------------------------------------------------
    def set(self, **values):
        for name, value in values.items():
            v = self.vars[name]
            vr = [v.valueReference]
            if v.type == "Real":
                self.fmu.setReal(vr, [float(value)])
            elif v.type == "Integer":
                self.fmu.setInteger(vr, [int(value)])
            elif v.type == "Boolean":
                self.fmu.setBoolean(vr, [bool(value)])
            else:
                self.fmu.setString(vr, [str(value)])

    def get(self, name):
        v = self.vars[name]
        vr = [v.valueReference]
        if v.type == "Real":
            return self.fmu.getReal(vr)[0]
        if v.type == "Integer":
            return self.fmu.getInteger(vr)[0]
        if v.type == "Boolean":
            return bool(self.fmu.getBoolean(vr)[0])
        return self.fmu.getString(vr)[0].decode()

    def output_names(self):
        return [v.name for v in self.md.modelVariables if v.causality == "output"]

    def input_names(self):
        return [v.name for v in self.md.modelVariables if v.causality == "input"]

    def outputs(self) -> dict:
        return {n: self.get(n) for n in self.output_names()}

    # lifecycle ----------------------------------------------------------------------
    def init(self):
        self.fmu.exitInitializationMode()

    def step(self, t, h):
        self.fmu.doStep(t, h)

    def close(self):
        if self.closed:
            return
        self.closed = True
        try:
            self.fmu.terminate()
        except FMICallException:
            pass
        self.fmu.freeInstance()


def assert_close(a: dict, b: dict, tol: float = 1e-12):
    """Same keys in the same order; floats within ``tol``, everything else equal."""
    assert list(a) == list(b)
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, float) or isinstance(y, float):
            assert abs(x - y) <= tol, (k, x, y)
        else:
            assert x == y, (k, x, y)
