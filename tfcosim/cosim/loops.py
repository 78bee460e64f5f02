"""Algebraic loops solved by fixed-point iteration at each communication point.

Components whose outputs depend directly on their inputs (declared
dependencies) and that feed each other form an algebraic loop
(:func:`tfcosim.cosim.wiring.dataflow_order` finds them). With
gauss-seidel the master steps the loop's components in one order as
usual; then, at the tick's end (and once after initialisation), it sweeps
the loop: every member sets its connected inputs from the value arrays and
gets its outputs again, without stepping (FMI allows setting inputs and
getting outputs at a communication point), until no loop output changes by
more than ``atol + rtol * |value|`` (Integers and Booleans: not at all).
When the sweeps stop contracting (the largest change has not shrunk for
:data:`STALL_SWEEPS` sweeps, e.g. a loop gain of magnitude 1 or more) or do
not converge within ``max_iterations``, a loop of Real outputs is solved by
Newton's method from the values before the sweeps: the residual is one sweep's
change ``G(y) - y`` of the loop outputs ``y``, its Jacobian by forward
differences (one sweep per output), at most :data:`NEWTON_ITERATIONS`
iterations with the same tolerance. A loop that neither converges (or with
a singular Jacobian: no unique solution) ends the run as failed with the
largest change. With jacobi every connection lags one step, so there is
no loop to solve.

Only systems with a loop pay: they step in the Python tick loop.
"""
from __future__ import annotations

from typing import Dict, List, Sequence

import numpy as np

from .algorithms import ALGORITHMS, GaussSeidel
from .errors import FmuCallError

__all__ = ["LoopSolver", "LoopNotConverged", "GaussSeidelLoops", "make_algorithm", "RTOL", "ATOL",
           "MAX_ITERATIONS", "STALL_SWEEPS", "NEWTON_ITERATIONS"]

#: default tolerances of the fixed-point iteration (relative, absolute) and its sweep limit
RTOL, ATOL, MAX_ITERATIONS = 1e-10, 1e-12, 100
#: sweeps without a smaller largest change after which the iteration turns to Newton's method
STALL_SWEEPS = 5
#: Newton iterations at most (each one sweep for the residual and one per loop output)
NEWTON_ITERATIONS = 50


class LoopNotConverged(FmuCallError):
    """A loop's fixed-point iteration did not converge: the run fails with this reason."""

    def __init__(self, members: Sequence[str], t: float, change: float, where: str, n: int):
        RuntimeError.__init__(self, f"algebraic loop between {', '.join(members)} did not converge at t={t:g} s: "
                                    f"{where} still changed by {change:.3g} after {n} iterations")
        self.component, self.function, self.status, self.t = members[0], "loop", 3, t


class LoopSolver:
    """The fixed-point iteration of one loop (see the module docstring)."""

    def __init__(self, members: Sequence[str], plans: Dict[str, object], exchange, rtol: float = RTOL,
                 atol: float = ATOL, max_iterations: int = MAX_ITERATIONS):
        self.members = list(members)
        self.plans = [plans[m] for m in self.members]
        self.rtol, self.atol, self.max_iterations = rtol, atol, max_iterations
        self.watch = []                       # (value array, slot indices, names, previous, now, |change|, excess)
        for arr in ("Real", "Int"):
            idx, names = [], []
            for (comp, var), (a, i) in exchange.out_index.items():
                if a == arr and comp in self.members:
                    idx.append(i)
                    names.append(f"{comp}.{var}")
            if idx:
                idx = np.array(idx, np.intp)
                Y = exchange.Y[arr]
                self.watch.append((Y, idx, names, np.zeros(len(idx), Y.dtype), np.zeros(len(idx), Y.dtype),
                                   np.zeros(len(idx)), np.zeros(len(idx))))
        #: the most sweeps one communication point needed (for the summary)
        self.most_iterations = 0
        #: communication points solved by Newton's method (for the summary)
        self.newton_points = 0
        #: Newton needs the loop's outputs all Real: the one watched array
        self._real = self.watch[0] if len(self.watch) == 1 and self.watch[0][0].dtype.kind == "f" else None
        if self._real is not None:
            self._y0 = np.zeros(len(self._real[1]))

    def _sweep(self, t: float) -> None:
        for p in self.plans:
            p.ports.push(p.fail, t)
            p.ports.pull(p.fail, t)

    def solve(self, t: float) -> int:
        """Sweep until converged at time ``t`` (Newton's method when the sweeps
        stall); returns the sweeps taken."""
        if self._real is not None:
            self._real[0].take(self._real[1], None, self._y0)
        best, stalled = np.inf, 0
        for n in range(1, self.max_iterations + 1):
            for Y, idx, _names, prev, _now, _d, _e in self.watch:
                Y.take(idx, None, prev)
            self._sweep(t)
            worst, where = 0.0, ""
            for Y, idx, names, prev, now, d, excess in self.watch:      # preallocated, nothing new per sweep
                Y.take(idx, None, now)
                np.subtract(now, prev, out=d, casting="unsafe")
                np.abs(d, out=d)
                if Y.dtype.kind == "f":         # |change| - (atol + rtol |value|)
                    np.abs(now, out=excess)
                    np.multiply(excess, -self.rtol, out=excess)
                    np.subtract(excess, self.atol, out=excess)
                    np.add(excess, d, out=excess)
                else:
                    excess[:] = d
                j = int(np.argmax(excess))
                if excess[j] > 0 and d[j] > worst:
                    worst, where = float(d[j]), names[j]
            if not where:
                self.most_iterations = max(self.most_iterations, n)
                return n
            if worst < best:
                best, stalled = worst, 0
            else:
                stalled += 1
            if stalled >= STALL_SWEEPS and self._real is not None:
                break
        if self._real is not None:
            return n + self._newton(t)
        raise LoopNotConverged(self.members, t, worst, where, self.max_iterations)

    def _newton(self, t: float) -> int:
        """Newton's method on ``F(y) = G(y) - y`` from the values before the
        sweeps (``G``: set the loop outputs to ``y``, one sweep, read them);
        returns the sweeps taken. Runs only where the fixed point failed."""
        Y, idx, names = self._real[0], self._real[1], self._real[2]
        y = self._y0.copy()
        n_out, sweeps = len(y), 0

        def residual(v):
            Y.put(idx, v)
            self._sweep(t)
            return Y.take(idx) - v

        worst, where = np.inf, names[0]
        for _ in range(NEWTON_ITERATIONS):
            f = residual(y)
            sweeps += 1
            excess = np.abs(f) - (self.atol + self.rtol * np.abs(y + f))
            j = int(np.argmax(excess))
            worst, where = float(abs(f[j])), names[j]
            if not np.all(np.isfinite(f)):
                break
            if excess[j] <= 0:                      # the arrays hold G(y), within tolerance of y
                self.most_iterations = max(self.most_iterations, sweeps)
                self.newton_points += 1
                return sweeps
            jac = np.empty((n_out, n_out))
            for k in range(n_out):
                h = 1e-7 * max(1.0, abs(y[k]))
                yk = y.copy()
                yk[k] += h
                jac[:, k] = (residual(yk) - f) / h
                sweeps += 1
            try:
                y = y - np.linalg.solve(jac, f)
            except np.linalg.LinAlgError:           # singular: no unique solution
                break
        raise LoopNotConverged(self.members, t, worst, where, self.max_iterations + sweeps)


class GaussSeidelLoops(GaussSeidel):
    """Gauss-seidel with the loops iterated after each tick (and once at the start)."""

    name = "gauss-seidel"

    def __init__(self, plans, schedule, exchange, start_time: float, n_ticks: int, loops: List[List[str]]):
        super().__init__(plans, schedule, exchange, start_time, n_ticks)
        by_name = {p.name: p for p in plans}
        self.solvers = tuple(LoopSolver(members, by_name, exchange) for members in loops)
        for s in self.solvers:
            s.solve(start_time)

    def compiled(self, stage, previous=None) -> None:
        """No C loop: the sweeps run in Python after each tick."""
        return None

    def step(self, n: int) -> None:
        super().step(n)
        t = self.t0 + (n + 1) * self.dt
        for s in self.solvers:
            s.solve(t)


def make_algorithm(coupling: str, plans, schedule, exchange, start_time: float, n_ticks: int,
                   loops: List[List[str]]):
    """The coupling's algorithm; gauss-seidel with loops iterates them."""
    if loops and coupling == "gauss-seidel":
        return GaussSeidelLoops(plans, schedule, exchange, start_time, n_ticks, loops)
    return ALGORITHMS[coupling](plans, schedule, exchange, start_time, n_ticks)
