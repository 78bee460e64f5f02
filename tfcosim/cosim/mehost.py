"""Model-exchange FMUs (FMI 2.0 and 3.0) as components of the co-simulation.

An FMU that offers only model exchange is integrated by the master itself:
each of its steps ``[t, t + h]`` runs fmpy's CVode solver (SUNDIALS, which
fmpy ships) from ``t`` to ``t + h``, with the inputs the master set held
over the step, handling the FMU's events as ``fmpy.simulate_fmu`` does:
time events (the step stops at the next event time), state events (the
solver's root finding on the event indicators), step events
(``completedIntegratorStep``), each followed by event mode, the discrete
state iteration and a solver reset. The solver is made once, after
initialisation, with fmpy's settings (relative tolerance 1e-5, maximum step
a fiftieth of the experiment), and lives across the master's steps, so one
FMU alone gives fmpy's numbers. A terminate request from the FMU ends the
run like a co-simulation FMU's, at the time it was made.

The values travel as for co-simulation FMUs (the get and set functions are
the same); the step is a Python call, so a system with such a component
steps in the Python tick loop.
"""
from __future__ import annotations

import math

__all__ = ["MeStep", "instantiate", "after_initialization", "do_step_call"]

#: fmpy's defaults for CVode in simulate_fmu
RELATIVE_TOLERANCE = 1e-5
MAX_STEP_FRACTION = 50.0


class _NoInput:
    """The solver's input hook: the master's inputs are held over a step."""

    @staticmethod
    def apply(*_args, **_kwargs):
        return None


class MeStep:
    """The integration state of one model-exchange component."""

    def __init__(self, c, start_time: float, stop_time: float):
        from fmpy.sundials import CVodeSolver
        self.c, self.fmu, self.fmi3 = c, c.fmu, c.fmi3
        md = c.md
        self.needs_step_events = bool(getattr(md.modelExchange, "needsCompletedIntegratorStep", False))
        self.terminate, self.last = False, float("nan")
        self.next_event = self._event_iteration()
        if self.terminate:
            return
        fmu = self.fmu
        self.solver = CVodeSolver(
            nx=md.numberOfContinuousStates, nz=md.numberOfEventIndicators, get_x=fmu.getContinuousStates,
            set_x=fmu.setContinuousStates,
            get_dx=fmu.getContinuousStateDerivatives if self.fmi3 else fmu.getDerivatives,
            get_z=fmu.getEventIndicators, input=_NoInput(), get_nominals=fmu.getNominalsOfContinuousStates,
            set_time=fmu.setTime, startTime=start_time,
            maxStep=(stop_time - start_time) / MAX_STEP_FRACTION, relativeTolerance=RELATIVE_TOLERANCE)
        self.time = self.start = start_time

    def _event_iteration(self):
        """The discrete state iteration, then continuous-time mode; the next time event or None."""
        fmu = self.fmu
        update = fmu.updateDiscreteStates if self.fmi3 else fmu.newDiscreteStates
        needed, next_event = True, None
        while needed and not self.terminate:
            needed, self.terminate, _nom, _val, defined, t_next = update()
            next_event = t_next if defined else None
        if not self.terminate:
            fmu.enterContinuousTimeMode()
        return next_event

    def step(self, t: float, h: float) -> bool:
        """Integrate to ``t + h``; False when the FMU asked to terminate (``self.last`` its time).
        The end is computed as fmpy computes its output points, ``start + k h``."""
        end = self.start + round((t + h - self.start) / h) * h
        time = self.time
        while time < end and not _close(time, end):
            target = end
            if self.next_event is not None and self.next_event < target and not _close(self.next_event, target):
                target = self.next_event
            time_event = self.next_event is not None and _close(target, self.next_event)
            state_event, _roots, time = self.solver.step(time, target)
            self.fmu.setTime(time)
            step_event = False
            if self.needs_step_events:
                step_event, self.terminate = self.fmu.completedIntegratorStep()
                if self.terminate:
                    break
            if time_event or state_event or step_event:
                self.fmu.enterEventMode()
                self.next_event = self._event_iteration()
                if self.terminate:
                    break
                self.solver.reset(time)
        self.time = time
        self.last = time
        return not self.terminate


def _close(a: float, b: float) -> bool:
    """fmpy's ``isclose`` for times."""
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12) or abs(a - b) <= 1e-13


def instantiate(c, unzip: str, name: str, callbacks, log_message):
    """The model-exchange instance of ``c`` (FMI 2: fmpy's ``FMU2Model``; FMI 3: ``FMU3Model``)."""
    ident = c.md.modelExchange.modelIdentifier
    if c.fmi3:
        from fmpy.fmi3 import FMU3Model
        fmu = FMU3Model(guid=c.md.guid, unzipDirectory=unzip, modelIdentifier=ident, instanceName=name)
        fmu.instantiate(loggingOn=True, logMessage=log_message)
    else:
        from fmpy.fmi2 import FMU2Model
        fmu = FMU2Model(guid=c.md.guid, unzipDirectory=unzip, modelIdentifier=ident, instanceName=name)
        fmu.instantiate(callbacks=callbacks, loggingOn=True)
    return fmu


def after_initialization(c, start_time: float, stop_time: float) -> None:
    """After ``exitInitializationMode``: the event iteration and the solver."""
    c.me = MeStep(c, start_time, stop_time)


class _Flags:
    """What :meth:`tfcosim.cosim.master.Master._check` reads after a refused step."""

    def __init__(self, c):
        self.c = c

    @property
    def terminate(self) -> bool:
        return self.c.me is not None and self.c.me.terminate

    @property
    def last(self) -> float:
        return self.c.me.last if self.c.me is not None else float("nan")


def do_step_call(c, t_arg, h_arg):
    """The step of a model-exchange component as a zero-argument call
    returning a status: 0, or 2 (discard) after a terminate request, 3 when
    the solver or the FMU failed (its message in the log)."""
    holder = c

    def step():
        me = holder.me
        if me.terminate:
            return 2
        try:
            return 0 if me.step(t_arg.value, h_arg.value) else 2
        except Exception as e:  # noqa: BLE001 - fmpy raises plain exceptions from the solver and the FMU
            holder.step_error = str(e)
            return 3
    c.step_flags = _Flags(c)
    return step
