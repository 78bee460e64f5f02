"""The multirate FMI 2.0 co-simulation master.

A general host for FMI 2.0 co-simulation FMUs (``tfcosim simulate`` runs any
SSP 1.0 system with it; ``tfcosim run`` the mission). Reads a system as
plain data (:class:`tfcosim.ssp.SystemDescription`), checks it against the
FMUs (:mod:`tfcosim.cosim.fmuload`, :mod:`tfcosim.cosim.wiring`), builds its
:class:`~tfcosim.cosim.schedule.Schedule`, instantiates every FMU with fmpy,
applies parameters, initialises in data-flow order and steps on an integer
tick grid with one of the algorithms of :mod:`tfcosim.cosim.algorithms`:

* ``gauss-seidel`` (default): in tick ``n`` (covering ``[t_n, t_{n+1}]``) a
  component is due when ``(n + 1) % r == 0`` and calls
  ``doStep(t_{n+1} - r*dt, r*dt)``; due components step in data-flow order,
  each reading what its predecessors produced in this tick;
* ``jacobi`` (libcosim's fixed-step rule, bit for bit): a component is due
  when ``n % r == 0`` and calls ``doStep(t_n, r*dt)``; all due components
  step on the inputs transferred so far; after tick ``n`` a connection is
  transferred when ``(n + 1) % lcm(r_src, r_dst) == 0``; times are integer
  nanoseconds as in libcosim (docs/interoperability.md).

Values travel through flat arrays that the FMUs write into directly
(:mod:`tfcosim.cosim.exchange`); every FMI call of the tick loop is resolved once
into a call without arguments. :meth:`Master.run` is: set up, then for every
tick the algorithm's ``step(n)`` and the recorder's row, and every
:data:`~tfcosim.cosim.observers.CHUNK` ticks the observers (non-finite guard,
signals, monitors, progress, streaming to a sink) of :mod:`tfcosim.cosim.observers`.
Real, Integer (with Enumeration), Boolean and String values are exchanged
and recorded; input tables (:class:`InputTable`) feed unconnected inputs. A
discarded step whose FMU reports ``fmi2Terminated`` (and no error message)
ends the run with status ``terminated``; when the FMU completed that step,
its end is recorded as the last row (docs/architecture.md).
"""
from __future__ import annotations

import ctypes
import functools
import re
import time as _time
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from .algorithms import ALGORITHMS, Plan, finish_tick
from .chunks import Run, flush_partial, run_chunks
from .errors import FmuCallError, MasterError, RunOutcome, TerminateRequest
from .exchange import Exchange
from .loops import make_algorithm
from .fmi3host import enter_initialization, exit_initialization, instantiate as instantiate3, set_value
from .fmuload import (Component, fmi2_callbacks, forget_modules_from, fmus_were_loaded, guid_alive, live_instances,
                      load_component, register_instance, unpack, unregister_instance)
from .record import RECORDS, unrecordable
from .observers import CHUNK, Monitor, Progress, Recorder, SigintGuard, check_chunk
from .schedule import Schedule
from .values import OK_OR_WARNING, STORE, InputTable, as_type, interpolate
from .wiring import (check_capabilities, dataflow_order, default_step, resolve_connections, resolve_inputs,
                     resolve_parameters)

__all__ = ["MasterError", "FmuCallError", "TerminateRequest", "RunOutcome", "InputTable", "Master",
           "COUPLINGS", "CHUNK", "live_instances", "fmus_were_loaded"]

COUPLINGS = tuple(ALGORITHMS)
#: old private names, kept for callers of this round (use tfcosim.cosim.values.as_type / interpolate)
_as_type, _interpolate = as_type, interpolate
#: pythonfmu's own log line after a Python exception (the FMU's message precedes it)
_RUNTIME_FATAL = "Fatal py exception encountered"
_INSTANCE_PREFIX = re.compile(r"^\w+ instance '[^']*': ")
#: fmi2StatusKind values
_FMI2_LAST_SUCCESSFUL_TIME, _FMI2_TERMINATED = 2, 3
_FMI2_DISCARD, _FMI2_ERROR = 2, 3




class Master:
    """Runs a :class:`~tfcosim.ssp.SystemDescription` with fmpy.

    Parameters
    ----------
    desc : SystemDescription
        Components (with extracted FMU paths), connections, parameters, steps.
    coupling : {"gauss-seidel", "jacobi"}
    base_step : float, optional
        Base step (s); default the description's, else the smallest
        component step.
    step_sizes : mapping, optional
        Component name -> step (s), overriding the description.
    parameters : mapping, optional
        ``(component, variable) -> value`` applied after the description's.
    order : sequence of str, optional
        Execution order (every component once), replacing the data-flow
        order derived from the declared dependencies.
    inputs : InputTable, optional
        Time-varying values for unconnected inputs.
    strict_parameters : bool
        False: a parameter of the description that names no variable of its
        FMU is a warning (:attr:`warnings`), not an error.
    record : {"outputs", "all"}
        What the rows hold: every output, or also every input, parameter
        and local, read at the communication points (:mod:`tfcosim.cosim.record`).

    The base step is, in this order: ``base_step``; the description's
    (``osp:FixedStepAlgorithm``); the smallest component step
    (``osp:StepSizeHint`` or ``step_sizes``); the FMUs' common
    ``DefaultExperiment`` step size. Without any, or when the FMUs' default
    steps differ, :class:`MasterError` asks for one.
    """

    def __init__(self, desc, coupling: str = "gauss-seidel", base_step: Optional[float] = None,
                 step_sizes: Optional[Mapping[str, float]] = None,
                 parameters: Optional[Mapping[Tuple[str, str], object]] = None,
                 order: Optional[Sequence[str]] = None, inputs: Optional[InputTable] = None,
                 strict_parameters: bool = True, record: str = "outputs"):
        if coupling not in COUPLINGS:
            raise MasterError(f"unknown coupling {coupling!r}; choose one of {', '.join(COUPLINGS)}")
        if record not in RECORDS:
            raise MasterError(f"unknown record {record!r}; choose one of {', '.join(RECORDS)}")
        self.record = record
        #: the component whose terminate request ended the last run, if one did
        self.terminate_requested_by: Optional[str] = None
        self.desc = desc
        self.coupling = coupling
        #: "c": gauss-seidel ticks run in C when they can (tfcosim/cosim/tickloop.py); "python": never
        self.tick_loop = "c"
        #: which loop the last run used ("c" or "python")
        self.tick_loop_used: Optional[str] = None
        #: (instance handles, Exchange, plans) of the last run: reused while the instances are
        #: (kept and reset between runs), with the C loop made over them
        self._bound = None
        self._ticks = None
        self.log: List[str] = []
        #: set-up findings that do not stop the run (e.g. suspicious declared dependencies)
        self.warnings: List[str] = []
        self._log_records: List[Tuple[str, int, str]] = []   # (instance, status, text)
        self._reset_ready = False                            # instances kept alive and reset
        self._unzipped: List[str] = []
        self._callbacks = None
        comps: Dict[str, Component] = {}
        for cd in desc.components:
            if cd.name in comps:
                raise MasterError(f"duplicate component name {cd.name!r}")
            comps[cd.name] = load_component(cd, desc, self.warnings)
            if record == "all":
                self.warnings += unrecordable(cd.name, comps[cd.name].md)
        self.comps = comps
        sched = Schedule.build({name: c.step_decl for name, c in comps.items()}, base_step,
                               getattr(desc, "base_step", None), step_sizes or {},
                               lambda: default_step(comps))
        for name, c in comps.items():
            c.ratio, c.step = sched.ratios[name], sched.step(name)
        self.base_step, self.base_step_source = sched.base_step, sched.base_step_source
        self.capabilities = check_capabilities(comps)
        self.links, self.transforms = resolve_connections(comps, desc)
        self._param_warnings = None if strict_parameters else self.warnings
        self.param_values = resolve_parameters(comps, desc, parameters or {}, self._param_warnings)
        self.input_table = resolve_inputs(comps, self.links, inputs)
        #: algebraic loops (components iterated together, tfcosim.cosim.loops); none with an order given
        self.loops: List[List[str]] = []
        self._order, self.order_source = dataflow_order(comps, self.links, self.warnings, order, self.loops)
        if self.loops and self.coupling == "jacobi":       # every connection lags a step: nothing to iterate
            self.order_source = self.order_source.replace("algebraic loops iterated", "algebraic loops lag a step")
            self.warnings.extend(f"algebraic loop between {', '.join(loop)}: with jacobi coupling its connections "
                                 "lag one step and the loop is not solved (gauss-seidel iterates it)"
                                 for loop in self.loops)
        #: the schedule, components in execution order
        self.plan: Schedule = sched.reordered(self._order)
        self.exchange: Optional[Exchange] = None
        self.columns: List[str] = []
        self.column_types: Dict[str, str] = {}
        #: column -> causality of its variable
        self.column_causality: Dict[str, str] = {}

    @property
    def order(self) -> List[str]:
        return list(self._order)

    def schedule(self) -> Dict[str, object]:
        """The plan as plain data (for summaries): base step and where it came
        from, coupling, execution order, each component's step, ratio, FMU and
        capability flags, and the set-up warnings."""
        return {
            "base_step_s": self.base_step, "base_step_source": self.base_step_source,
            "coupling": self.coupling, "order": list(self._order), "order_source": self.order_source,
            "components": {name: {"fmu": self.comps[name].fmu_path.name, "step_s": self.comps[name].step,
                                  "ratio": self.comps[name].ratio, **self.capabilities[name]}
                           for name in self._order},
            "warnings": list(self.warnings),
        }

    # -------------------------------------------------------------- FMU life
    def _instantiate(self):
        if self._reset_ready:
            self._reset_ready = False
            return                      # instances kept alive and reset by the previous run
        records = self._log_records
        self._callbacks = cb = fmi2_callbacks(self.log, records)
        self._unzipped = []
        for name in self._order:
            c = self.comps[name]
            if self.capabilities[name]["canBeInstantiatedOnlyOncePerProcess"] and guid_alive(c.md.guid):
                raise MasterError(f"{name}: {c.fmu_path.name} can be instantiated only once per process "
                                  "(canBeInstantiatedOnlyOncePerProcess=true) and another instance is alive")
            unzip, temporary = unpack(c)       # ours: the build cache's copy, never deleted
            if temporary:
                self._unzipped.append(unzip)
            try:
                c.fmu = instantiate3(c, unzip, name, self.log, records, cb)
            except Exception as e:  # noqa: BLE001 - fmpy raises plain Exception (no binary, bad binary, NULL)
                text = str(e).replace(str(unzip).rstrip("/\\") + "/", "").strip()
                log = self._last_log(name)
                raise MasterError(f"{name}: cannot instantiate {c.fmu_path.name}: {text}"
                                  + (f": {log}" if log else "")) from None
            c.alive = True
            c.handle = c.fmu.component
            register_instance(c)

    def _free(self):
        self._bound = self._ticks = None      # a new instance may get a freed one's address
        for c in self.comps.values():
            if c.alive:
                try:
                    c.fmu.terminate()
                except Exception:  # noqa: BLE001 - an FMU in error state may refuse
                    pass
                try:
                    c.fmu.freeInstance()
                except Exception:  # noqa: BLE001
                    pass
                c.alive = False
                unregister_instance(c)
        import shutil
        for d in self._unzipped:
            shutil.rmtree(d, ignore_errors=True)
        forget_modules_from(self._unzipped)
        self._unzipped = []

    def _reset_all(self) -> None:
        """fmi2Reset every instance (back to its instantiated state, default
        start values) so the next :meth:`run` skips extraction and
        instantiation; on any failure free everything instead."""
        try:
            for c in self.comps.values():
                c.fmu.reset()
            self._reset_ready = True
        except Exception:  # noqa: BLE001 - fall back to a clean free
            self._reset_ready = False
            self._free()

    def set_parameters(self, parameters: Optional[Mapping[Tuple[str, str], object]] = None) -> None:
        """Replace the overrides applied (after the description's values) at the next run."""
        self.param_values = resolve_parameters(self.comps, self.desc, parameters or {},
                                               None if self._param_warnings is None else [])

    def close(self) -> None:
        """Free instances kept alive by ``run(keep_instances=True)``."""
        self._reset_ready = False
        self._free()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _last_log(self, comp: str) -> str:
        """The message that explains a failed call of ``comp``, on one line:
        its last error-status message of its own (not the runtime's generic
        "Fatal py exception" line that pythonfmu adds after it), else its last
        message of any kind; the redundant "<Model> instance '<comp>': "
        prefix is dropped."""
        mine = [(st, text) for inst, st, text in self._log_records if inst == comp]
        own = [text for st, text in mine if st >= 3 and not text.startswith(_RUNTIME_FATAL)]
        text = own[-1] if own else (mine[-1][1] if mine else "")
        text = _INSTANCE_PREFIX.sub("", text, count=1) if f"instance {comp!r}: " in text else text
        return "; ".join(part.strip() for part in text.splitlines() if part.strip())

    def _check(self, c, fn: str, status: int, t: float):
        if status > OK_OR_WARNING:
            if fn == "fmi2DoStep" and c.step_flags is not None:     # FMI 3, model exchange
                fn = c.step_label
                if status == _FMI2_DISCARD and c.step_flags.terminate:
                    self.terminate_requested_by = c.name
                    raise TerminateRequest(c.name, t, c.step_flags.last)
                if c.step_error:
                    raise FmuCallError(c.name, fn, status, t, c.step_error)
            if fn == "fmi2DoStep" and status == _FMI2_DISCARD:
                self._raise_if_terminate_request(c, t)
            raise FmuCallError(c.name, fn, status, t, self._last_log(c.name))

    def _raise_if_terminate_request(self, c, t: float) -> None:
        """A discarded step is a terminate request when the FMU says so
        (fmi2GetBooleanStatus(fmi2Terminated) true) and its last message does
        not have error status: the pythonfmu 0.7 runtime reports
        fmi2Terminated after every discard, also after a failed step that it
        explains with an error message (our FMUs do)."""
        flag = ctypes.c_int(0)
        try:
            st = c.fmu.dll.fmi2GetBooleanStatus(c.handle, _FMI2_TERMINATED, ctypes.byref(flag))
        except Exception:  # noqa: BLE001 - a binary without the function
            return
        if st > OK_OR_WARNING or not flag.value:
            return
        mine = [status for inst, status, _text in self._log_records if inst == c.name]
        if mine and mine[-1] >= _FMI2_ERROR:
            return
        last = ctypes.c_double(float("nan"))
        try:
            if c.fmu.dll.fmi2GetRealStatus(c.handle, _FMI2_LAST_SUCCESSFUL_TIME, ctypes.byref(last)) > OK_OR_WARNING:
                last.value = float("nan")
        except Exception:  # noqa: BLE001
            pass
        self.terminate_requested_by = c.name
        raise TerminateRequest(c.name, t, last.value)

    def _apply_parameters(self):
        for (comp, name), (v, value) in self.param_values.items():
            try:
                set_value(self.comps[comp], v, value)
            except Exception as e:  # noqa: BLE001 - fmpy raises FMICallException
                raise FmuCallError(comp, f"fmi{3 if self.comps[comp].fmi3 else 2}Set{STORE[v.type]}({name}={value!r})",
                                   getattr(e, "status", 3), 0.0, self._last_log(comp)) from None

    def _fail(self, c: Component):
        """``fail(label, status, t)`` for the calls of ``c``: raises its error."""
        return functools.partial(self._check, c)

    def _initialize(self, start_time: float, stop_time: float) -> Dict[str, Plan]:
        self.terminate_requested_by = None
        for name in self._order:
            if not self.comps[name].fmi3:
                self.comps[name].fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
        self._apply_parameters()
        for name in self._order:
            try:
                enter_initialization(self.comps[name], start_time, stop_time)
            except Exception as e:  # noqa: BLE001
                raise FmuCallError(name, "fmi2EnterInitializationMode", getattr(e, "status", 3), start_time,
                                   self._last_log(name)) from None
        handles = tuple(self.comps[name].handle for name in self._order)
        if self._bound is not None and self._bound[0] == handles:
            ex, plans = self._bound[1:]      # the same instances (kept and reset): the same calls
        else:
            ex = Exchange(self._order, self.comps, self.links, self.input_table, self.transforms, self.record)
            plans = {name: Plan(self.comps[name], ex.bind(self.comps[name]), self._fail(self.comps[name]))
                     for name in self._order}
            self._bound, self._ticks = (handles, ex, plans), None
        self.exchange = ex
        self.columns, self.column_types, self.column_causality = ex.columns, ex.column_types, ex.column_causality
        if self.input_table is not None:     # inputs at the start time, as before an event
            for Y, a, b, V in ex.table_values(np.array([start_time]), after_event=False):
                Y[a:b] = V[0]
        done = set()
        for name in self._order:
            c, p = self.comps[name], plans[name]
            if c.sources <= done:
                p.ports.push(p.fail, start_time)
            try:
                exit_initialization(c)
            except Exception as e:  # noqa: BLE001
                raise FmuCallError(name, "fmi2ExitInitializationMode", getattr(e, "status", 3), start_time,
                                   self._last_log(name)) from None
            p.ports.pull(p.fail, start_time)
            done.add(name)
        for name in self._order:   # late inputs (e.g. controller -> vehicle)
            plans[name].ports.push(plans[name].fail, start_time)
        if self.input_table is not None:     # the values a first step reads
            for Y, a, b, V in ex.table_values(np.array([start_time]), after_event=True):
                Y[a:b] = V[0]
        return plans

    # ------------------------------------------------------------------ run
    def run(self, stop_time: float, start_time: float = 0.0, progress: bool = False,
            monitor: Optional[Monitor] = None, keep_instances: bool = False,
            sink: Optional[Callable[[np.ndarray, np.ndarray, List[str]], None]] = None,
            observers: Sequence[Monitor] = ()) -> RunOutcome:
        """Simulate ``[start_time, stop_time]``; always frees every instance
        (or, with ``keep_instances``, resets them for the next run).

        ``monitor(time, data, k0, k1)`` is called every :data:`CHUNK` ticks
        with the rows recorded so far; returning ``(row, reason)`` or
        ``(row, reason, status)`` stops the run at ``row`` (e.g. seabed
        contact, status "stopped"; goal reached, status "ok"). ``observers``
        are more callables of the same kind, called after it in turn (e.g.
        a test's hook acting at a simulated time).

        Streaming: with ``sink(time, block, columns)`` every recorded row is
        handed over exactly once, in order, in blocks of up to :data:`CHUNK`
        rows (``block[i, j]`` is column ``columns[j]`` at ``time[i]``; the
        arrays are reused after the call). The master then holds only one
        chunk in memory, whatever the stop time: ``monitor`` sees that window
        (rows and indices relative to it), and the returned outcome holds
        only the rows of the last window.
        """
        n_ticks = self.plan.ticks(stop_time, start_time)
        r = Run(start_time, stop_time, n_ticks, self.base_step,
                 tuple(m for m in (monitor, *observers) if m is not None), sink,
                 SigintGuard(),    # a signal -> stop at the next chunk (see SigintGuard)
                 Progress(n_ticks, progress))
        wall0 = _time.perf_counter()
        try:
            self._set_up_run(r)
            run_chunks(r)
        except TerminateRequest as e:
            self._terminated(r, e)
        except KeyboardInterrupt:
            r.last_row = flush_partial(r.rec, r.k0, r.n)
            r.status, r.reason = "interrupted", r.guard.reason(start_time + r.last_row * r.dt)
        except FmuCallError as e:
            r.last_row = flush_partial(r.rec, r.k0, r.n)
            r.status, r.reason = "failed", str(e)
            if r.guard.hit or "KeyboardInterrupt" in r.reason:   # a Ctrl-C that landed inside an FMU
                r.status, r.reason = "interrupted", r.guard.reason(start_time + r.last_row * r.dt)
        finally:
            r.bar.close()
            r.guard.restore()
            self._after_run(r, keep_instances)
        if sink is not None and r.rec is not None and r.rec.delivered < r.last_row:
            r.rec.deliver(sink, r.last_row)   # rows before a failure
        return self._outcome(r, _time.perf_counter() - wall0)

    def _set_up_run(self, r: Run) -> None:
        """Instantiate, initialise, the coupling algorithm, the recorder and
        (when it can be built) the C tick loop."""
        self._instantiate()
        r.plans = self._initialize(r.start_time, r.stop_time)
        if self.exchange.n_str and r.sink is not None:
            raise MasterError("a results sink takes numeric outputs only; this system has String outputs")
        r.algorithm = make_algorithm(self.coupling, [r.plans[c] for c in self._order], self.plan, self.exchange,
                                     r.start_time, r.n_ticks, self.loops)
        r.rec = Recorder(self.exchange, r.n_ticks, r.start_time, r.dt, streaming=r.sink is not None)
        ticks = r.algorithm.compiled(r.rec.stage, self._ticks) if self.tick_loop == "c" else None
        self._ticks = ticks if ticks is not None else self._ticks
        r.ticks = ticks
        self.tick_loop_used = "c" if ticks is not None else "python"

    def _terminated(self, r: Run, e: TerminateRequest) -> None:
        """An FMU asked to terminate: the rows up to its last valid point."""
        rec = r.rec
        r.last_row = flush_partial(rec, r.k0, r.n)
        if finish_tick(r.algorithm, r.plans[e.component], r.n, e.t, e.last_successful):
            rec.row(0)                         # the FMU completed its step: the tick's end is valid
            rec.flush(1)
            r.last_row = r.n + 1
        else:                                  # rows up to the requesting component's step start
            r.last_row = min(r.last_row, max(0, int(round((e.t - r.start_time) / r.dt))))
        r.status, r.reason = "terminated", str(e)
        stop = check_chunk(rec, min(r.k0, r.last_row), r.last_row, r.guard, r.monitors) if rec is not None else None
        if stop is not None:
            r.last_row, r.status, r.reason = stop

    def _after_run(self, r: Run, keep_instances: bool) -> None:
        """Every instance freed, or, with ``keep_instances`` after a run that
        ended well, terminated and reset for the next run."""
        if keep_instances and r.status in ("ok", "stopped", "terminated") and r.rec is not None:
            for c in self.comps.values():
                try:
                    c.fmu.terminate()
                except Exception:  # noqa: BLE001
                    pass
            self._reset_all()
        else:
            self._reset_ready = False
            self._free()

    def _outcome(self, r: Run, wall: float) -> RunOutcome:
        if r.rec is None:
            if r.status == "ok":
                raise RuntimeError("no result")  # pragma: no cover
            time, data = np.zeros(0), {}
        else:
            time, data = r.rec.time(r.last_row), r.rec.data(r.last_row, self.columns)
        return RunOutcome(time=time, data=data, status=r.status, reason=r.reason,
                          t_end=r.start_time + r.last_row * r.dt if r.rec is not None else r.start_time,
                          wall_time_s=wall, columns=list(self.columns),
                          signum=r.guard.signum if r.status == "interrupted" else None)
