"""In-process reference loop: the four components called directly on the
gauss-seidel multirate schedule of ``docs/architecture.md`` (the same
:class:`~tfcosim.cosim.schedule.Schedule` and algorithm shape as the FMU master).

This is the yardstick for the FMU master (same numbers to 1e-9) and the
fast path for parameter studies. Parameters are given per component with
the FMU variable names (as in an SSV file), so a scenario is one mapping
whatever engine runs it.
"""
from __future__ import annotations

import dataclasses
from typing import Dict, Mapping, NamedTuple

import numpy as np

from tfcosim_physics.controller import BacksteppingController, ControllerOutput, ControllerParams
from tfcosim_physics.extractor import ExtractorOutput, ExtractorParams, TerrainExtractor
from tfcosim_physics.seabed import load_seabed
from tfcosim_physics.sounders import SounderArray, SounderParams, SounderReading
from tfcosim_physics.vehicle import (AuvDynamics, CurrentParams, NavigationParams, VehicleInitial,
                                     VehicleOutputs, VehicleParams)

from ..cosim.observers import CHUNK
from ..cosim.schedule import BASE_STEP, Schedule, ScheduleError
from ..util.errors import BadInput

__all__ = ["COMPONENTS", "OUTPUTS", "BASE_STEP", "DEFAULT_RATIOS", "System", "build_system",
           "reference_schedule", "InProcessGaussSeidel", "run_reference", "columns"]

#: Steps as multiples of the base step (50 Hz / 2 Hz, the paper's rates).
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
    vw_used = set()
    pv, ps, pe, pc = (dict(params.get(c, {})) for c in COMPONENTS)
    current = _pick(CurrentParams, pv, vw_used)
    current_file = str(pv.pop("current_file", "") or "").strip()
    current_origin = str(pv.pop("current_origin", "") or "")
    if current_file:
        if current.active:
            raise ValueError("vehicle.current_file and vehicle.current_speed/current_shear: give one")
        from tfcosim_physics.vehicle.current_netcdf import load_current
        current = load_current(current_file, current_origin)
    veh = AuvDynamics(_pick(VehicleParams, pv, vp_used), _pick(VehicleInitial, pv, vi_used),
                      current, _pick(NavigationParams, pv, vw_used))
    terrain = str(ps.pop("terrain", "table3"))
    seabed = load_seabed(terrain)
    snd = SounderArray(_pick(SounderParams, ps, s_used), seabed)
    ext = TerrainExtractor(_pick(ExtractorParams, pe, e_used))
    ctl = BacksteppingController(_pick(ControllerParams, pc, c_used), _pick(VehicleParams, pc, cv_used))
    for comp, given, used in (("vehicle", pv, vp_used | vi_used | vw_used), ("sounders", ps, s_used),
                              ("extractor", pe, e_used), ("controller", pc, c_used | cv_used)):
        extra = set(given) - used
        if extra:
            raise KeyError(f"unknown parameter {comp}.{sorted(extra)[0]}")
    return System(veh, snd, ext, ctl, seabed)


class _Loop:
    """The four components behind one interface: ``<component>(h)`` steps
    that component over ``h`` seconds on the latest outputs of the others
    (what the FMU master's connections carry) and keeps its outputs."""

    def __init__(self, sysm: System):
        self.sysm = sysm
        veh, snd, ext, ctl = sysm.vehicle, sysm.sounders, sysm.extractor, sysm.controller
        self.yv = yv = veh.outputs()
        self.ys = ys = snd.measure(yv.x, yv.y, yv.z, yv.theta, yv.psi)
        self.ye = ye = ext.update(ys.d1, ys.d2, ys.d3, ys.valid1, ys.valid2, ys.valid3, yv.z, yv.theta, yv.u,
                                  dt=0.0, x=yv.x_nav, y=yv.y_nav, psi=yv.psi_nav, age=ys.age)
        self.yc = ctl.update(ye.z_d, yv.z, yv.theta, yv.q, yv.u, yv.w, yv.x_nav, yv.y_nav, yv.psi_nav, yv.r,
                             z_d_rate=ye.z_d_rate, chi=yv.chi_nav)
        # the two 50 Hz calls, bound once
        self._vehicle_step, self._controller_update = veh.step, ctl.update

    def vehicle(self, h: float) -> None:
        yc = self.yc
        self.yv = self._vehicle_step(h, yc.delta_s, yc.delta_r, yc.tau_u)

    def sounders(self, h: float) -> None:
        yv = self.yv
        self.ys = self.sysm.sounders.measure(yv.x, yv.y, yv.z, yv.theta, yv.psi, dt=h)

    def extractor(self, h: float) -> None:
        ys, yv = self.ys, self.yv
        self.ye = self.sysm.extractor.update(ys.d1, ys.d2, ys.d3, ys.valid1, ys.valid2, ys.valid3,
                                             yv.z, yv.theta, yv.u, dt=h, x=yv.x_nav, y=yv.y_nav,
                                             psi=yv.psi_nav, age=ys.age)

    def controller(self, h: float) -> None:
        ye, yv = self.ye, self.yv
        self.yc = self._controller_update(ye.z_d, yv.z, yv.theta, yv.q, yv.u, yv.w, yv.x_nav, yv.y_nav,
                                          yv.psi_nav, yv.r, z_d_rate=ye.z_d_rate, dt=h, chi=yv.chi_nav)


class InProcessGaussSeidel:
    """The gauss-seidel algorithm of :mod:`tfcosim.cosim.algorithms` over the
    in-process components: in tick ``n`` the components due
    (``(n + 1) % r == 0``, precomputed per phase by the schedule) step over
    ``r * base_step`` in the schedule's order."""

    def __init__(self, loop: _Loop, schedule: Schedule):
        self.cycle = tuple(tuple((getattr(loop, name), schedule.step(name)) for name in due)
                           for due in schedule.gs_cycle())
        self.period = schedule.period

    def step(self, n: int) -> None:
        for component, h in self.cycle[(n + 1) % self.period]:
            component(h)


def reference_schedule(ratios: Mapping[str, int] | None = None, base_step: float = BASE_STEP) -> Schedule:
    """The four components' schedule (in :data:`COMPONENTS` order): the
    default ratios (50 Hz / 2 Hz) updated with ``ratios``, validated as the
    FMU master validates steps."""
    r = dict(DEFAULT_RATIOS)
    r.update(ratios or {})
    unknown = set(r) - set(COMPONENTS)
    if unknown:
        raise ScheduleError(f"step size given for unknown component {sorted(unknown)[0]!r}")
    return Schedule.build({c: r[c] * base_step for c in COMPONENTS}, base_step=base_step)


def reference_blocks(sysm: System, schedule: Schedule, n_steps: int, chunk: int = CHUNK):
    """The loop itself: rows 0 .. ``n_steps`` of the :func:`columns` (row k =
    the outputs at t_k, row 0 the initial exchange), yielded ``chunk`` rows at
    a time in one reused buffer (copy what you keep). Bounded memory; a
    consumer that stops iterating stops the simulation there."""
    loop = _Loop(sysm)
    step = InProcessGaussSeidel(loop, schedule).step
    buf = np.empty((chunk, len(columns())))
    rows = []
    k = 0
    while k <= n_steps:
        m = min(chunk, n_steps + 1 - k)
        for i in range(k, k + m):
            if i:
                step(i - 1)
            rows.append(loop.yv + loop.ys + loop.ye + loop.yc)   # one row: the four output tuples
        buf[:m] = rows      # one conversion per chunk
        rows.clear()
        yield buf[:m]
        k += m


def run_reference(params: Mapping[str, Mapping[str, object]] | None, stop_time: float,
                  ratios: Mapping[str, int] | None = None, base_step: float = BASE_STEP,
                  schedule: Schedule | None = None):
    """Run the closed loop in-process on ``schedule`` (default: the
    :func:`reference_schedule` of ``ratios`` and ``base_step``).

    Returns
    -------
    time : (N+1,) ndarray, s
    data : dict ``"Component.variable" -> (N+1,) ndarray``, plus
        ``altitude_true`` (m) at every base step.
    system : System, the components after the run.
    """
    schedule = (schedule or reference_schedule(ratios, base_step)).reordered(COMPONENTS)
    n_steps = schedule.ticks(stop_time)
    sysm = build_system(params)
    cols = columns()
    out = np.concatenate([block.copy() for block in reference_blocks(sysm, schedule, n_steps)]) \
        if n_steps >= 0 else np.empty((0, len(cols)))
    time = schedule.time(np.arange(n_steps + 1))
    data = {c: out[:, i] for i, c in enumerate(cols)}
    data["altitude_true"] = sysm.seabed.depth_array(data["vehicle.x"], data["vehicle.y"]) - data["vehicle.z"]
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
    for comp, classes in (("vehicle", (VehicleParams, VehicleInitial, CurrentParams, NavigationParams)), ("sounders", (SounderParams,)),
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


def prepare_reference(desc, overrides, steps, coupling="gauss-seidel"):
    """The system and schedule of ``tfcosim run --engine reference``: the
    components built from the SSP's bindings and ``overrides``, on the
    schedule the FMU master would use (its validation and base step; the
    FMUs' default step is the 50 Hz base step). Run it with
    :func:`reference_blocks`."""
    if coupling != "gauss-seidel":
        raise BadInput("the reference engine implements the gauss-seidel schedule only")
    schedule = Schedule.build({c.name: c.step_size for c in desc.components}, None,
                              getattr(desc, "base_step", None), dict(steps or {}), lambda: BASE_STEP)
    return build_system(params_from_description(desc, overrides)), schedule.reordered(COMPONENTS)
