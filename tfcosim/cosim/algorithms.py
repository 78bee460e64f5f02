"""The two co-simulation algorithms of the master, each a short ``step(n)``
over prepared per-component plans (libcosim's separation of algorithm,
observer and slave).

* :class:`GaussSeidel`: in tick ``n`` the components due
  (``(n + 1) % r == 0``) set their inputs from the value arrays, step
  ``[t_(n+1-r), t_(n+1)]`` and get their outputs, in data-flow order, so
  each reads what its predecessors produced in this tick.
* :class:`Jacobi`: libcosim 0.11's fixed-step algorithm, bit for bit
  (verified with mock FMUs, tests/tfcosim/test_interop_rules.py): due
  components (``n % r == 0``) step from ``t_n`` on the values transferred so
  far, each destination keeping its last transferred inputs in its own
  buffers; then every component that finished a step gets its outputs, and
  after tick ``n`` a connection is transferred when ``(n + 1) % lcm(r_src,
  r_dst) == 0`` (at ``n = 0``: all of them, from the initial values). Time
  as libcosim computes it: integer nanoseconds, ``t_n = ns / 1e9`` and
  ``h = t_(n+r) - t_n`` (+-1 ulp on ``h``; the closed loop amplifies such
  differences, so matching libcosim over a mission needs them bit-equal).

The due pattern repeats with the lcm of the ratios, so the per-phase lists
of due plans, gets and transfers are precomputed (:class:`~tfcosim.cosim.schedule.Schedule`).
Gauss-seidel's ticks also run in C, a chunk at a time, with the same calls
(:meth:`GaussSeidel.compiled`, ``tfcosim/cosim/tickloop.py``).
"""
from __future__ import annotations

import ctypes
import functools
from typing import Callable, List, Sequence

import numpy as np

from .exchange import ARRAY, TYPES, Exchange, Ports, raw_call
from .schedule import Schedule
from .tickloop import CompiledTicks, NotCompilable, library
from .values import OK_OR_WARNING

__all__ = ["Plan", "GaussSeidel", "Jacobi", "ALGORITHMS", "finish_tick"]


class Plan:
    """One component's calls in the tick loop."""

    __slots__ = ("name", "ratio", "h", "ports", "gathers", "sets", "gets", "do_step", "t_arg", "h_arg",
                 "fail", "jsets", "jset_labels")

    def __init__(self, c, ports: Ports, fail: Callable[[str, int, float], None]):
        self.name, self.ratio, self.h, self.ports = c.name, c.ratio, c.step, ports
        self.gathers, self.sets, self.gets = ports.gathers, ports.sets, ports.gets
        #: fmi2DoStep(handle, t, h, fmi2True) with t and h in these two ctypes doubles
        self.t_arg, self.h_arg = ctypes.c_double(0.0), ctypes.c_double(c.step)
        if getattr(c, "model_exchange", False):
            from .mehost import do_step_call as me_step
            self.do_step = me_step(c, self.t_arg, self.h_arg)
        elif getattr(c, "fmi3", False):
            from .fmi3host import do_step_call
            self.do_step = do_step_call(c, self.t_arg, self.h_arg)
        else:
            self.do_step = raw_call(c.fmu.dll.fmi2DoStep, ctypes.c_void_p(c.fmu.component), self.t_arg,
                                    self.h_arg, ctypes.c_int(1))
        #: ``fail(label, status, t)`` raises the error of a failed call (with the FMU's message)
        self.fail = fail
        self.jsets, self.jset_labels = (), ()


class GaussSeidel:
    """Gauss-seidel multirate stepping (see the module docstring)."""

    name = "gauss-seidel"

    def __init__(self, plans: Sequence[Plan], schedule: Schedule, exchange: Exchange, start_time: float,
                 n_ticks: int):
        by_name = {p.name: p for p in plans}
        self.cycle = tuple(tuple(by_name[n] for n in due) for due in schedule.gs_cycle())
        self.period = schedule.period
        self.t0, self.dt = start_time, schedule.base_step
        # tick n: a due component reads an input table at its step's start time
        self.feed = tuple(exchange.table_feed_gs(n_ticks, start_time, self.dt, schedule.ratios)) \
            if exchange.input_table is not None else ()

    def compiled(self, stage, previous: "CompiledTicks | None" = None) -> "CompiledTicks | None":
        """The same ticks in C (:class:`~tfcosim.cosim.tickloop.CompiledTicks`,
        staging the recorder's rows ``stage``), or None: no compiler, or a
        call the C loop cannot make (String values). ``previous``: the C loop
        of an earlier run, reused when it was made from the same plans."""
        lib = library()
        if lib is None:
            return None
        if previous is not None and previous.reuse(self.cycle, self.t0, self.dt, stage, self.feed):
            return previous
        try:
            return CompiledTicks(lib, self.cycle, self.t0, self.dt, stage, self.feed)
        except NotCompilable:
            return None

    def rest_of_tick(self, n: int, after: Plan) -> None:
        """Tick ``n`` from the plan after ``after`` on (``after`` completed its
        step and asked to terminate): the later due components step, as in
        :meth:`step`."""
        n1 = n + 1
        due = self.cycle[n1 % self.period]
        for p in due[due.index(after) + 1:]:
            t = self.t0 + (n1 - p.ratio) * self.dt
            p.ports.push(p.fail, t)
            p.t_arg.value = t
            st = p.do_step()
            if st > OK_OR_WARNING:
                p.fail("fmi2DoStep", st, t)
            p.ports.pull(p.fail, t + p.h)

    def step(self, n: int) -> None:
        n1 = n + 1
        for Y, a, b, V in self.feed:
            Y[a:b] = V[n]
        t0, dt = self.t0, self.dt
        for p in self.cycle[n1 % self.period]:
            t = t0 + (n1 - p.ratio) * dt
            for take in p.gathers:
                take()
            for call in p.sets:
                if call() > OK_OR_WARNING:
                    p.ports.push(p.fail, t)       # repeats the calls to raise with the FMU's message
            p.t_arg.value = t
            st = p.do_step()
            if st > OK_OR_WARNING:
                p.fail("fmi2DoStep", st, t)
            for call in p.gets:
                if call() > OK_OR_WARNING:
                    p.ports.pull(p.fail, t + p.h)


def _moved_then(move, set_call):
    def call():
        move()
        return set_call()
    return call


def _transfer_whole(Y, src, buf):
    return functools.partial(Y.take, src, None, buf)


def _transfer_part(Y, src, buf, sel):
    def move():
        buf[sel] = Y[src]
    return move


class Jacobi:
    """libcosim's fixed-step algorithm (see the module docstring)."""

    name = "jacobi"

    def __init__(self, plans: Sequence[Plan], schedule: Schedule, exchange: Exchange, start_time: float,
                 n_ticks: int):
        self.ns0, self.dns = schedule.jacobi_clock(start_time)
        self.t0, self.dt = start_time, schedule.base_step
        period = self.period = schedule.period
        moves: List[tuple] = []               # (lcm, transfer call)
        for p in plans:
            sets, labels = [], []
            for ty in TYPES:
                lk, src = exchange.inputs_of(p.name, ty)
                if not lk:
                    continue
                Y = exchange.Y[ARRAY[ty]]
                buf = Y[src].copy()
                moved = exchange.transform_call(p.name, lk)
                if moved is None:
                    sets.append(exchange.set_call(p.name, ty, lk, buf))
                else:                          # the transformed values of the transferred ones
                    out = buf.copy()
                    sets.append(_moved_then(moved(buf, out), exchange.set_call(p.name, ty, lk, out)))
                labels.append(f"fmi2Set{ty}")
                lcms = np.array([schedule.transfer_period(s, p.name) for s, sv, dv in lk])
                for L in sorted(set(lcms.tolist())):
                    sel = np.flatnonzero(lcms == L)
                    if len(sel) == len(lk):
                        moves.append((L, _transfer_whole(Y, src, buf)))
                    else:
                        moves.append((L, _transfer_part(Y, src[sel], buf, sel)))
            p.jsets, p.jset_labels = tuple(sets), tuple(labels)
        # per phase of the period: the plans due, the transfers after the tick
        # (a plan due at phase k starts a step at n with n % period == k and ends one at n + 1 with
        # (n + 1) % period == k: one table for both)
        self.due = tuple(tuple(p for p in plans if k % p.ratio == 0) for k in range(period))
        self.moves = tuple(tuple(m for L, m in moves if n % L == 0) for n in range(period))
        self.feed = tuple(exchange.table_values(start_time + (np.arange(n_ticks) + 1) * self.dt, after_event=True)) \
            if exchange.input_table is not None else ()

    def compiled(self, stage, previous=None) -> None:
        """No C loop for this algorithm: its Python :meth:`step` runs."""
        return None

    def rest_of_tick(self, n: int, after: Plan) -> None:
        """Tick ``n`` from the plan after ``after`` on (``after`` completed its
        step and asked to terminate): the later due components step, then the
        gets and transfers of the tick, as in :meth:`step`."""
        due = self.due[n % self.period]
        self._step_plans(due[due.index(after) + 1:], n)
        n1 = n + 1
        phase = n1 % self.period
        for p in self.due[phase]:
            p.ports.pull(p.fail, self.t0 + n1 * self.dt)
        self._transfer(n, phase)

    def step(self, n: int) -> None:
        self._step_plans(self.due[n % self.period], n)
        n1 = n + 1
        phase = n1 % self.period
        for p in self.due[phase]:
            for call in p.gets:
                if call() > OK_OR_WARNING:
                    p.ports.pull(p.fail, self.t0 + n1 * self.dt)
        self._transfer(n, phase)

    def _step_plans(self, plans: Sequence[Plan], n: int) -> None:
        """Set the inputs of ``plans`` from their buffers and step each from tick ``n``."""
        ns0, dns = self.ns0, self.dns
        t = (ns0 + n * dns) / 1e9
        for p in plans:
            for call, label in zip(p.jsets, p.jset_labels):
                st = call()
                if st > OK_OR_WARNING:
                    p.fail(label, st, t)
            p.t_arg.value = t
            p.h_arg.value = (ns0 + (n + p.ratio) * dns) / 1e9 - t
            st = p.do_step()
            if st > OK_OR_WARNING:
                p.fail("fmi2DoStep", st, t)

    def _transfer(self, n: int, phase: int) -> None:
        """After tick ``n``: the input table's next values, then the transfers of ``phase``."""
        for Y, a, b, V in self.feed:
            Y[a:b] = V[n]
        for move in self.moves[phase]:
            move()


ALGORITHMS = {"gauss-seidel": GaussSeidel, "jacobi": Jacobi}


def finish_tick(algorithm, plan: Plan, n: int, step_start: float, last_successful) -> bool:
    """After ``plan`` asked to terminate in tick ``n`` (its step from
    ``step_start``): when the FMU completed that step (its last successful
    time is the step's end) and the step ends with the tick, get its
    outputs and finish the tick, so that the tick's end is a valid point to
    record, as fmpy and OMSimulator record it. Returns whether it did; False
    (nothing changed) otherwise, or when a call of the rest fails."""
    from .errors import FmuCallError, TerminateRequest
    t_end = step_start + plan.h
    tick_end = algorithm.t0 + (n + 1) * algorithm.dt
    tol = 1e-9 * max(1.0, abs(t_end))
    if last_successful is None or not abs(last_successful - t_end) <= tol or not abs(tick_end - t_end) <= tol:
        return False
    try:
        if isinstance(algorithm, GaussSeidel):
            plan.ports.pull(plan.fail, t_end)
        algorithm.rest_of_tick(n, plan)
    except (FmuCallError, TerminateRequest):
        return False
    return True
