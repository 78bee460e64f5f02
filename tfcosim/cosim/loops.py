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
Not converging within ``max_iterations`` sweeps ends the run as failed with
the largest change. With jacobi every connection lags one step, so there is
no loop to solve.

Only systems with a loop pay: they step in the Python tick loop.
"""
from __future__ import annotations

from typing import Dict, List, Sequence

import numpy as np

from .algorithms import ALGORITHMS, GaussSeidel
from .errors import FmuCallError

__all__ = ["LoopSolver", "LoopNotConverged", "GaussSeidelLoops", "make_algorithm", "RTOL", "ATOL",
           "MAX_ITERATIONS"]

#: default tolerances of the fixed-point iteration (relative, absolute) and its sweep limit
RTOL, ATOL, MAX_ITERATIONS = 1e-10, 1e-12, 100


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

    def solve(self, t: float) -> int:
        """Sweep until converged at time ``t``; returns the sweeps taken."""
        for n in range(1, self.max_iterations + 1):
            for Y, idx, _names, prev, _now, _d, _e in self.watch:
                Y.take(idx, None, prev)
            for p in self.plans:
                p.ports.push(p.fail, t)
                p.ports.pull(p.fail, t)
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
        raise LoopNotConverged(self.members, t, worst, where, self.max_iterations)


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
