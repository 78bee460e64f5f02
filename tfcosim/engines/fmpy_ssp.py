"""fmpy's own SSP runner (``fmpy.ssp.simulation.simulate_ssp``, single
rate) on our package, for the interoperability matrix."""
from __future__ import annotations

import time as _time
from typing import Optional

import numpy as np

from ..cosim.master import RunOutcome
from .base import EngineError
from .plan import make_plan, validate_stop

__all__ = ["run_fmpy_ssp"]


def run_fmpy_ssp(ssp_path, desc, stop: float, step_size: Optional[float] = None) -> RunOutcome:
    """``fmpy.ssp.simulation.simulate_ssp`` on the package, single rate.

    fmpy's runner parses the component-level ParameterBindings but never
    applies them, so the run's parameter values are passed as its
    ``parameter_set`` (system-level names). It cannot set String parameters
    (``set_value`` raises "Unsupported type: String"): a run whose values
    include a String other than the FMU's default raises
    :class:`EngineError`. Its rows are labelled with the step's *start*
    time but hold the values after the step; they are shifted here onto
    our grid (row k = values at t_k), and row 0 (which fmpy does not record)
    is left NaN."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet

    plan = make_plan(desc, None, None)
    h = step_size or plan.base_step
    n = validate_stop(stop, h)
    strings = {k: v for k, v in plan.params.items() if isinstance(v, str)}
    for (c, name), value in strings.items():
        default = plan.master.comps[c].vars[name].start
        if value != default:
            raise EngineError(f"fmpy simulate_ssp cannot set String parameter {c}.{name}={value!r}")
    ps = ParameterSet(name="tfcosim", parameters=[
        Parameter(name=f"{c}.{name}", value=value) for (c, name), value in plan.params.items()
        if not isinstance(value, str)])
    wall0 = _time.perf_counter()
    res = simulate_ssp(str(ssp_path), stop_time=stop, step_size=h, parameter_set=ps)
    wall = _time.perf_counter() - wall0
    rows = min(len(res), n)
    data = {}
    for col in plan.columns:
        a = np.full(n + 1, np.nan)
        a[1:rows + 1] = np.asarray(res[col][:rows], float)
        data[col] = a
    out = RunOutcome(time=np.arange(n + 1) * h, data=data, status="ok", reason="", t_end=n * h,
                     wall_time_s=wall, columns=list(plan.columns))
    out.engine_info = {"engine": "fmpy.ssp", "multirate": False, "step_size_s": h,
                       "wall_per_step_us": wall / max(rows, 1) * 1e6}
    return out
