"""In-process reference loop: the four components called directly on the
gauss-seidel multirate schedule of ``docs/architecture.md``.

This is the yardstick for the FMU master (same numbers to 1e-9) and the
fast path for parameter studies. Parameters are given per component with
the FMU variable names (as in an SSV file), so a scenario is one mapping
whatever engine runs it.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Dict, Mapping, NamedTuple

import numpy as np

from components.controller import BacksteppingController, ControllerOutput, ControllerParams
from components.extractor import ExtractorOutput, ExtractorParams, TerrainExtractor
from components.seabed import load_seabed
from components.sounders import SounderArray, SounderParams, SounderReading
from components.vehicle import AuvDynamics, VehicleInitial, VehicleOutputs, VehicleParams

__all__ = ["COMPONENTS", "OUTPUTS", "BASE_STEP", "DEFAULT_RATIOS", "System", "build_system",
           "run_reference", "columns"]

BASE_STEP = 0.02
#: Steps as multiples of the base step (SPEC §3 default: 50 Hz / 2 Hz).
DEFAULT_RATIOS = {"vehicle": 1, "sounders": 25, "extractor": 25, "controller": 1}
COMPONENTS = ("vehicle", "sounders", "extractor", "controller")
OUTPUTS = {
    "vehicle": VehicleOutputs._fields,
    "sounders": SounderReading._fields,
    "extractor": ExtractorOutput._fields,
    "controller": ControllerOutput._fields,
}


def columns():
    """Result columns after ``time``: ``Component.variable`` for every output."""
    return [f"{c}.{v}" for c in COMPONENTS for v in OUTPUTS[c]]


def _pick(cls, values: Mapping, used: set):
    names = {f.name for f in dataclasses.fields(cls)}
    kw = {k: v for k, v in values.items() if k in names}
    used.update(kw)
    return cls(**kw)


class System(NamedTuple):
    vehicle: AuvDynamics
    sounders: SounderArray
    extractor: TerrainExtractor
    controller: BacksteppingController
    seabed: object


def build_system(params: Mapping[str, Mapping[str, object]] | None = None) -> System:
    """Instantiate the components from per-component parameter mappings.

    Raises ``KeyError`` naming ``component.variable`` for an unknown name.
    """
    params = params or {}
    unknown = set(params) - set(COMPONENTS)
    if unknown:
        raise KeyError(f"unknown component(s): {sorted(unknown)}")
    vp_used, vi_used, s_used, e_used, c_used, cv_used = set(), set(), set(), set(), set(), set()
    pv, ps, pe, pc = (dict(params.get(c, {})) for c in COMPONENTS)
    veh = AuvDynamics(_pick(VehicleParams, pv, vp_used), _pick(VehicleInitial, pv, vi_used))
    terrain = str(ps.pop("terrain", "table3"))
    seabed = load_seabed(terrain)
    snd = SounderArray(_pick(SounderParams, ps, s_used), seabed)
    ext = TerrainExtractor(_pick(ExtractorParams, pe, e_used))
    ctl = BacksteppingController(_pick(ControllerParams, pc, c_used), _pick(VehicleParams, pc, cv_used))
    for comp, given, used in (("vehicle", pv, vp_used | vi_used), ("sounders", ps, s_used),
                              ("extractor", pe, e_used), ("controller", pc, c_used | cv_used)):
        extra = set(given) - used
        if extra:
            raise KeyError(f"unknown parameter {comp}.{sorted(extra)[0]}")
    return System(veh, snd, ext, ctl, seabed)


def run_reference(params: Mapping[str, Mapping[str, object]] | None = None, stop_time: float = 566.0,
                  ratios: Mapping[str, int] | None = None, base_step: float = BASE_STEP):
    """Run the closed loop in-process.

    Returns
    -------
    time : (N+1,) ndarray, s
    data : dict ``"Component.variable" -> (N+1,) ndarray``, plus
        ``altitude_true`` (m) at every base step.
    system : System, the components after the run.
    """
    r = dict(DEFAULT_RATIOS)
    r.update(ratios or {})
    rv, rs, re_, rc = (int(r[c]) for c in COMPONENTS)
    n_steps = int(round(stop_time / base_step))
    sysm = build_system(params)
    veh, snd, ext, ctl, seabed = sysm
    cols = columns()
    out = np.empty((n_steps + 1, len(cols)))
    nv, ns, ne = len(OUTPUTS["vehicle"]), len(OUTPUTS["sounders"]), len(OUTPUTS["extractor"])

    yv = veh.outputs()
    ys = snd.measure(yv.x, yv.y, yv.z, yv.theta, yv.psi)
    ye = ext.update(ys.d1, ys.d2, ys.d3, ys.valid1, ys.valid2, ys.valid3, yv.z, yv.theta, yv.u,
                    dt=0.0, x=yv.x, y=yv.y, psi=yv.psi)
    yc = ctl.update(ye.z_d, yv.z, yv.theta, yv.q, yv.u, yv.w, yv.x, yv.y, yv.psi, yv.r,
                    z_d_rate=ye.z_d_rate)
    row_s, row_e, row_c = ys, ye, yc
    out[0, :nv] = yv
    out[0, nv:nv + ns] = ys
    out[0, nv + ns:nv + ns + ne] = ye
    out[0, nv + ns + ne:] = yc
    for n in range(n_steps):
        k = n + 1
        if k % rv == 0:
            yv = veh.step(rv * base_step, yc.delta_s, yc.delta_r, yc.tau_u)
        if k % rs == 0:
            ys = snd.measure(yv.x, yv.y, yv.z, yv.theta, yv.psi)
            row_s = ys
        if k % re_ == 0:
            ye = ext.update(ys.d1, ys.d2, ys.d3, ys.valid1, ys.valid2, ys.valid3,
                            yv.z, yv.theta, yv.u, dt=re_ * base_step, x=yv.x, y=yv.y, psi=yv.psi)
            row_e = ye
        if k % rc == 0:
            yc = ctl.update(ye.z_d, yv.z, yv.theta, yv.q, yv.u, yv.w, yv.x, yv.y, yv.psi, yv.r,
                            z_d_rate=ye.z_d_rate, dt=rc * base_step)
            row_c = yc
        row = out[k]
        row[:nv] = yv
        row[nv:nv + ns] = row_s
        row[nv + ns:nv + ns + ne] = row_e
        row[nv + ns + ne:] = row_c
    time = np.arange(n_steps + 1) * base_step
    data = {c: out[:, i] for i, c in enumerate(cols)}
    data["altitude_true"] = seabed.depth_array(data["vehicle.x"], data["vehicle.y"]) - data["vehicle.z"]
    return time, data, sysm


def params_from_description(desc, overrides=None) -> Dict[str, Dict[str, object]]:
    """SSP parameter bindings ``(component, variable) -> value`` as the
    per-component mappings :func:`build_system` takes."""
    out: Dict[str, Dict[str, object]] = {c: {} for c in COMPONENTS}
    items = list(desc.parameters.items()) + list((overrides or {}).items())
    for (comp, var), value in items:
        if comp not in out:
            raise KeyError(f"unknown component {comp!r}")
        out[comp][var] = value
    # values given as text (from --set) take the type of the dataclass default
    types = {}
    for comp, classes in (("vehicle", (VehicleParams, VehicleInitial)), ("sounders", (SounderParams,)),
                          ("extractor", (ExtractorParams,)), ("controller", (ControllerParams, VehicleParams))):
        types[comp] = {f.name: type(f.default) for cls in classes for f in dataclasses.fields(cls)}
    for comp, vals in out.items():
        for var, value in list(vals.items()):
            t = types[comp].get(var)
            if isinstance(value, str) and t in (float, int):
                vals[var] = t(float(value))
            elif isinstance(value, float) and t is int and value.is_integer():
                vals[var] = int(value)
    return out


def run_reference_outcome(desc, overrides, steps, stop_time, coupling="gauss-seidel"):
    """The reference loop as a :class:`tfcosim.master.RunOutcome` (same
    columns as the FMU master) for ``tfcosim run --engine reference``."""
    import time as _t
    from .master import RunOutcome
    if coupling != "gauss-seidel":
        raise ValueError("the reference engine implements the gauss-seidel schedule only")
    ratios = {}
    for c in desc.components:
        h = steps.get(c.name) or c.step_size or BASE_STEP
        ratios[c.name] = int(round(h / BASE_STEP))
    t0 = _t.perf_counter()
    time, data, _ = run_reference(params_from_description(desc, overrides), stop_time, ratios)
    data.pop("altitude_true", None)
    return RunOutcome(time=time, data=data, status="ok", t_end=float(time[-1]),
                      wall_time_s=_t.perf_counter() - t0, columns=columns())
