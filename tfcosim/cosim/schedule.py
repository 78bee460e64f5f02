"""The multirate schedule as plain data: base step, each component's ratio,
which components are due in a tick, and the time formula.

Built and validated once (:meth:`Schedule.build`) from the system's step
hints, the base step (given, from the system, or derived) and per-component
step overrides; used by the FMU master (both couplings), the in-process
reference loop and the other engines. Every component steps every ``r``
base steps (integer ``r >= 1``, its *ratio*); tick ``n`` covers
``[t_n, t_(n+1)]`` with ``t_n = t0 + n * base_step``.

* gauss-seidel: a component is due in tick ``n`` when ``(n + 1) % r == 0``
  and steps ``[t_(n+1-r), t_(n+1)]`` (:meth:`Schedule.gs_cycle`);
* jacobi (libcosim's fixed-step rule): due when ``n % r == 0``, steps
  ``[t_n, t_(n+r)]`` with times in integer nanoseconds
  (:meth:`Schedule.jacobi_clock`); a connection is transferred after tick
  ``n`` when ``(n + 1) % lcm(r_src, r_dst) == 0``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

from .errors import MasterError

__all__ = ["BASE_STEP", "Schedule", "ScheduleError", "step_for_rate"]

#: s, the mission's base step (50 Hz); the one definition in the project
BASE_STEP = 0.02


#: a step, rate, base step or stop time the schedule cannot run (the master's
#: set-up error: callers and messages are the same whichever validates)
ScheduleError = MasterError


def step_for_rate(rate, option: str, base_step: float = BASE_STEP) -> Optional[float]:
    """The step (s) of a rate option (Hz), ``None`` for ``None``: a whole
    multiple of ``base_step``, else :class:`ScheduleError` naming ``option``
    and the value (e.g. ``--control-rate 3 Hz: its step 0.333333 s is not an
    integer multiple of the 0.02 s base step``)."""
    if rate is None:
        return None
    try:
        rate = float(rate)
    except (TypeError, ValueError):
        raise ScheduleError(f"{option} {rate!r}: not a number") from None
    if not (math.isfinite(rate) and rate > 0):
        raise ScheduleError(f"{option} {rate!r}: must be a positive rate in Hz")
    step = 1.0 / rate
    ratio = step / base_step
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ScheduleError(f"{option} {rate:g} Hz: its step {step:g} s is not an integer multiple of "
                            f"the {base_step:g} s base step (50 Hz / integer)")
    return round(ratio) * base_step


@dataclass(frozen=True)
class Schedule:
    """Base step (s), where it came from, and each component's ratio (in the
    order given, normally the execution order). Build it with :meth:`build`."""

    base_step: float
    ratios: Dict[str, int]
    base_step_source: str = "given"
    #: lcm of the ratios: the due pattern repeats with this period
    period: int = field(init=False)

    def __post_init__(self):
        p = 1
        for r in self.ratios.values():
            p = p * r // math.gcd(p, r)
        object.__setattr__(self, "period", p)

    # ------------------------------------------------------------ building
    @classmethod
    def build(cls, declared: Mapping[str, Optional[float]], base_step: Optional[float] = None,
              system_base_step: Optional[float] = None,
              overrides: Optional[Mapping[str, float]] = None,
              default_step: Optional[Callable[[], float]] = None) -> "Schedule":
        """Validate the steps once and derive the ratios.

        ``declared``: component -> its step hint (s) or ``None`` (runs at the
        base step); ``overrides``: component -> step (s) replacing the hint.
        The base step is, in this order: ``base_step``; ``system_base_step``
        (the system description's); the smallest component step;
        ``default_step()`` (e.g. the FMUs' common DefaultExperiment step,
        which raises when there is none). Refuses, with one line naming the
        component and value: an override for an unknown component, a step
        that is not a positive finite number, a base step that is not, and a
        step that is not a whole multiple (>= 1) of the base step.
        """
        overrides = overrides or {}
        for name in overrides:
            if name not in declared:
                raise ScheduleError(f"step size given for unknown component {name!r}")
        steps = {}
        for name, hint in declared.items():
            h = overrides.get(name, hint)
            if h is not None and not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0):
                raise ScheduleError(f"{name}: step size {h!r} must be a positive finite number")
            steps[name] = h
        base, source = base_step, "given"
        if base is None and system_base_step is not None:
            base, source = system_base_step, "system description (osp:FixedStepAlgorithm baseStepSize)"
        if base is None:
            known = [h for h in steps.values() if h is not None]
            if known:
                base, source = min(known), "smallest component step size"
            elif default_step is not None:
                base, source = default_step(), "FMUs' DefaultExperiment stepSize"
            else:
                raise ScheduleError("no base step: the system gives none and no component states a step size")
        if not (isinstance(base, (int, float)) and math.isfinite(base) and base > 0):
            raise ScheduleError(f"base step {base!r} must be a positive finite number")
        base = float(base)
        ratios = {}
        for name, h in steps.items():
            h = h if h is not None else base
            ratio = Fraction(h / base).limit_denominator(1000)
            if ratio.denominator != 1 or abs(float(ratio) * base - h) > 1e-9 * h or ratio < 1:
                raise ScheduleError(f"{name}: step size {h:g} s is not an integer multiple of the base step "
                                    f"{base:g} s (ratio {h / base:.6g})")
            ratios[name] = int(ratio)
        return cls(base, ratios, source)

    def reordered(self, order: Sequence[str]) -> "Schedule":
        """The same schedule with the components in ``order``."""
        return Schedule(self.base_step, {n: self.ratios[n] for n in order}, self.base_step_source)

    # ------------------------------------------------------------- queries
    def step(self, name: str) -> float:
        """Component ``name``'s step (s): ``ratio * base_step``."""
        return self.ratios[name] * self.base_step

    def ticks(self, stop_time, start_time: float = 0.0) -> int:
        """Number of base steps from ``start_time`` to ``stop_time``; refuses a
        stop time that is not finite, not after the start, or not a whole
        number of base steps after it."""
        if not (isinstance(stop_time, (int, float)) and math.isfinite(stop_time)):
            raise ScheduleError(f"stop time {stop_time!r} must be a finite number")
        if not stop_time > start_time:
            raise ScheduleError(f"stop time {stop_time!r} must be greater than the start time {start_time!r}")
        dt = self.base_step
        n = int(round((stop_time - start_time) / dt))
        if abs(n * dt - (stop_time - start_time)) > 1e-9 * max(1.0, stop_time):
            raise ScheduleError(f"stop time {stop_time:g} s is not a whole number of base steps ({dt:g} s)")
        return n

    def time(self, n: int, start_time: float = 0.0) -> float:
        """``t_n = start_time + n * base_step`` (the master's and the recorder's formula)."""
        return start_time + n * self.base_step

    def gs_due(self, n: int) -> List[str]:
        """Components due in gauss-seidel tick ``n``: ``(n + 1) % r == 0``."""
        return [c for c, r in self.ratios.items() if (n + 1) % r == 0]

    def gs_cycle(self) -> List[Tuple[str, ...]]:
        """``cycle[(n + 1) % period]`` = the components due in gauss-seidel
        tick ``n`` (in this schedule's order), precomputed once."""
        return [tuple(c for c, r in self.ratios.items() if phase % r == 0) for phase in range(self.period)]

    def gs_window(self, name: str, n: int, start_time: float = 0.0) -> Tuple[float, float]:
        """``(t, h)`` of ``name``'s gauss-seidel step in tick ``n``:
        ``t = t0 + (n + 1 - r) * base_step``, ``h = r * base_step``."""
        r = self.ratios[name]
        return start_time + (n + 1 - r) * self.base_step, r * self.base_step

    def jacobi_due(self, n: int) -> List[str]:
        """Components due in jacobi tick ``n``: ``n % r == 0``."""
        return [c for c, r in self.ratios.items() if n % r == 0]

    def jacobi_clock(self, start_time: float = 0.0) -> Tuple[int, int]:
        """libcosim's clock: start and base step in integer nanoseconds;
        ``t_n = (ns0 + n * dns) / 1e9`` and a step from ``t_n`` lasts
        ``(ns0 + (n + r) * dns) / 1e9 - t_n``."""
        return int(round(start_time * 1e9)), int(round(self.base_step * 1e9))

    def transfer_period(self, src: str, dst: str) -> int:
        """Jacobi: a connection ``src -> dst`` is transferred after tick ``n``
        when ``(n + 1) % lcm(r_src, r_dst) == 0`` (an input table, not a
        component, counts as ratio 1)."""
        return math.lcm(self.ratios.get(src, 1), self.ratios[dst])

    def as_dict(self) -> Dict[str, object]:
        """Plain data for summaries."""
        return {"base_step_s": self.base_step, "base_step_source": self.base_step_source,
                "ratios": dict(self.ratios), "steps_s": {n: self.step(n) for n in self.ratios}}
