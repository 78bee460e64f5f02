"""Resolving a run for an engine that is not our master: the system checked
by the master's own constructor (names, types, parameters, steps), the
effective parameter values and step sizes, whether the package's own
bindings describe the run, a start-up check in our master, the stop time.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from ..cosim.master import Master, MasterError, RunOutcome
from ..cosim.schedule import Schedule
from .base import TYPES, EngineError, engine_available, open_sink

__all__ = ["Plan", "prepare_external", "make_plan", "effective_description", "same_as_package", "start_check", "validate_stop"]


# --------------------------------------------------------------------------
# Resolving the run: the master's own checks, effective parameters and steps
# --------------------------------------------------------------------------
@dataclasses.dataclass
class Plan:
    """A run resolved by our master's constructor (which checks the system),
    in the terms an external engine needs."""
    master: Master                          #: validated, never run
    order: List[str]                        #: data-flow order (the master's)
    columns: List[str]
    outputs: Dict[str, Dict[str, List[Tuple[str, int]]]]   #: comp -> type -> [(name, vr)]
    ratios: Dict[str, int]
    base_step: float
    params: Dict[Tuple[str, str], Any]      #: typed effective values (desc + overrides)
    schedule: Schedule                      #: the run's schedule, in data-flow order


def make_plan(desc, overrides, steps) -> Plan:
    """Resolve ``desc`` with ``overrides`` (parameters) and ``steps`` (step
    overrides) by constructing (never running) our master."""
    m = Master(desc, coupling="jacobi", step_sizes=dict(steps or {}),
               parameters=dict(overrides or {}))
    order = m.order
    outputs, columns = {}, []
    for name in order:
        md = m.comps[name].md
        outputs[name] = {t: [] for t in TYPES}
        for v in md.modelVariables:
            if v.causality == "output" and v.type in TYPES:
                outputs[name][v.type].append((v.name, v.valueReference))
                columns.append(f"{name}.{v.name}")
    params = {key: value for key, (v, value) in m.param_values.items()}
    sched = m.plan      # the schedule, in data-flow order
    return Plan(m, order, columns, outputs, dict(sched.ratios), sched.base_step, params, sched)


def effective_description(desc, overrides=None, steps=None):
    """A copy of ``desc`` with the run's parameter values (typed by the FMUs'
    variable types, overrides applied) and effective step sizes."""
    plan = make_plan(desc, overrides, steps)
    comps = [dataclasses.replace(c, step_size=plan.ratios[c.name] * plan.base_step)
             for c in desc.components]
    return dataclasses.replace(desc, components=comps, parameters=dict(plan.params),
                               base_step=plan.base_step)


def same_as_package(desc, plan: Plan, steps) -> Optional[str]:
    """None if the package's own bindings and step hints give exactly this
    run, else the reason why not."""
    from .. import ssp as sspmod
    if steps:
        return "rate override (" + ", ".join(f"{k}={v:g} s" for k, v in sorted(steps.items())) + ")"
    ssd = getattr(desc, "ssd_path", None) or Path(desc.extract_dir) / sspmod.SSD_NAME
    if not Path(ssd).is_file():
        return f"no SSD at {ssd}"
    problems = [p for p in sspmod.engine_compatibility_issues(ssd)
                if "ParameterBindings" in p or "prefix" in p or "StepSizeHint" in p]
    if problems:
        return problems[0]
    base = sspmod.read_ssp(Path(ssd).parent)
    try:   # the package's own values, typed by the FMUs as the run's are
        own = Master(base, coupling="jacobi").param_values
    except MasterError as e:
        return f"the package's own bindings do not load: {e}"
    typed_own = {key: value for key, (v, value) in own.items()}
    if typed_own != plan.params:
        diff = sorted(set(typed_own.items()) ^ set(plan.params.items()), key=str)
        (c, n), _ = diff[0]
        return f"parameter {c}.{n} differs from the package's component-level bindings"
    for c in desc.components:
        if c.step_size is None and plan.ratios[c.name] != 1:
            return f"{c.name} has no step-size hint"
    return None


def start_check(plan: Plan, engine: str) -> Optional[RunOutcome]:
    """Instantiate, parameterise, initialise and take one base step in our
    master first. libcosim 0.11 aborts the whole process (std::terminate
    from its thread pool) when an FMU fails during initialisation, and Ecos
    0.7.2 ignores the failure and runs on with a dead instance; both would
    turn a bad parameter into a crash or into wrong numbers. Returns a
    failed outcome without rows (as our master gives for a rejected setup),
    or None when the system starts."""
    pre = plan.master.run(plan.base_step)
    if pre.status == "ok":
        return None
    out = RunOutcome(time=np.zeros(0), data={}, status="failed",
                     reason=f"{engine} not started: {pre.reason}", columns=list(plan.columns))
    out.engine_info = {"engine": engine, "preflight": pre.reason}
    return out


def validate_stop(stop, base_step, start=0.0) -> int:
    """Base steps from ``start`` to ``stop`` (the schedule's rule and messages)."""
    return Schedule(base_step, {}).ticks(stop, start)


def prepare_external(engine: str, desc, overrides, steps, stop, sink, preflight: bool,
                     start_time: float = 0.0) -> Tuple[Plan, int, Optional[RunOutcome]]:
    """What every external engine does before it loads anything: check that
    ``engine`` can run here (:class:`EngineError` otherwise), resolve the
    plan, validate the stop time, open the sink's file, and with
    ``preflight`` start the system in our master first (a bad parameter then
    fails cleanly instead of aborting the process). Returns the plan, the
    number of base steps and, when the preflight failed, its outcome."""
    reason = engine_available(engine)
    if reason:
        raise EngineError(reason)
    plan = make_plan(desc, overrides, steps)
    n_ticks = validate_stop(stop if stop is not None else desc.stop_time, plan.base_step, start_time)
    if sink is not None:
        open_sink(sink, plan.columns)
    return plan, n_ticks, (start_check(plan, engine) if preflight else None)
