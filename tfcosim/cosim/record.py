"""What a run records, and what it tells about the FMUs it ran.

``record="outputs"`` (the default) records every output of every component;
``record="all"`` also its inputs, parameters, calculated parameters and
locals: each is read with the FMU's own get function at the component's
communication points (after initialisation, then after each of its steps),
in the same calls as its outputs, so the default run makes no extra FMI
call. Variables that the value arrays cannot hold (FMI 3 arrays, Binary,
Clock) are left out with a warning.

:func:`capabilities_used` describes each FMU of a finished run: its FMI
version and interface, the capability flags of its modelDescription, and
the features of the master that the run used for it.
"""
from __future__ import annotations

from typing import Dict, List

from .values import EXCHANGED_TYPES

__all__ = ["RECORDS", "RECORDED_CAUSALITIES", "recorded_variables", "unrecordable", "capabilities_used"]

#: the choices of ``record``
RECORDS = ("outputs", "all")
#: causalities recorded by ``record="all"`` (an FMU's independent variable, time, is the time column)
RECORDED_CAUSALITIES = ("output", "input", "parameter", "calculatedParameter", "local")


def _recordable(v) -> bool:
    return v.type in EXCHANGED_TYPES and not getattr(v, "dimensions", None)


def recorded_variables(md, record: str) -> List[object]:
    """The variables of an FMU (modelDescription order) that ``record`` records."""
    wanted = ("output",) if record == "outputs" else RECORDED_CAUSALITIES
    return [v for v in md.modelVariables if v.causality in wanted and _recordable(v)]


def unrecordable(name: str, md) -> List[str]:
    """The warning for the variables ``record="all"`` leaves out of component ``name``, if any."""
    left = [v.name for v in md.modelVariables
            if v.causality in RECORDED_CAUSALITIES[1:] and not _recordable(v)]
    if not left:
        return []
    shown = ", ".join(left[:5]) + (f" and {len(left) - 5} more" if len(left) > 5 else "")
    return [f"{name}: {len(left)} variable(s) are not recorded (arrays, Binary or Clock): {shown}"]


def _features(master, name: str) -> List[str]:
    """The master's features that the run used for component ``name``."""
    c = master.comps[name]
    feats = []
    if c.model_exchange:
        feats.append("model-exchange integration (CVode)")
    if c.ratio > 1:
        feats.append("multirate step")
    mine = [(v, tr) for (d, v), tr in master.transforms.items() if d == name]
    converted = {cn.end_connector for cn in getattr(master.desc, "connections", ())
                 if cn.end_element == name and getattr(cn, "unit_conversion", False)}
    if any(tr[2] is not None for _v, tr in mine):
        feats.append("mapping transformation")
    if any(tr[2] is None and v not in converted for v, tr in mine):
        feats.append("linear transformation")
    if converted:
        feats.append("unit conversion")       # with any linear transformation composed into it
    if master.input_table is not None and any(comp == name for comp, _v in master.input_table[1]):
        feats.append("input table")
    if any(name in loop for loop in master.loops):
        feats.append("algebraic loop")
    if master.terminate_requested_by == name:
        feats.append("terminate request")
    return feats


#: capability flags of the modelDescription reported per FMU (None where its interface has none)
FLAGS = ("canHandleVariableCommunicationStepSize", "canGetAndSetFMUstate", "canSerializeFMUstate",
         "needsExecutionTool", "canBeInstantiatedOnlyOncePerProcess", "providesDirectionalDerivative",
         "providesAdjointDerivatives", "needsCompletedIntegratorStep")


def capabilities_used(master) -> Dict[str, Dict[str, object]]:
    """``{component: {fmu, fmi_version, interface, generation_tool, capability flags, features}}``
    of a run: what each FMU declares and what the master used of it."""
    out = {}
    for name in master.order:
        c = master.comps[name]
        iface = c.md.modelExchange if c.model_exchange else c.md.coSimulation
        flags = {f: (bool(getattr(iface, f)) if hasattr(iface, f) else None) for f in FLAGS}
        out[name] = {"fmu": c.fmu_path.name, "fmi_version": str(c.md.fmiVersion),
                     "interface": "model exchange" if c.model_exchange else "co-simulation",
                     "generation_tool": c.md.generationTool, **flags, "features": _features(master, name)}
    return out
