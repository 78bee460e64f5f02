"""The variable table of the tfcosim FMUs: :class:`Var` and the helpers that declare one.

Each wrapper declares ONE ordered variable table (a tuple of :class:`Var`).
The same table

* registers the pythonfmu variables at run time (``TableSlave`` in
  ``fmus/_base.py``; registration order = value reference = table order), and
* is read by ``tfcosim.build.modeldesc`` to write ``modelDescription.xml``
  (units, descriptions, start values, dependencies),

so the XML and the running FMU cannot drift apart. The table is FMI-version
neutral (plain type/causality/variability words) so that an FMI 3 emitter can
use it unchanged; nothing here needs pythonfmu.

Bundled in each FMU as ``resources/tfcosim_fmu_vars.py`` (``tfcosim.build``
``VARS_MODULE``); ``fmus/_base.py`` re-exports every name of ``__all__``, so
the wrappers import all of it from there.
"""
from __future__ import annotations

import dataclasses
from typing import Any, Callable, Dict, Iterable, Mapping, NamedTuple, Optional, Sequence, Tuple

if __package__:   # source tree: fmus._vars
    from tfcosim_physics._params import fields_with_meta
else:             # inside the FMU as tfcosim_fmu_vars, beside the bundled physics package
    from tfcosim_components._params import fields_with_meta

__all__ = ["Var", "REAL", "INTEGER", "BOOLEAN", "STRING", "INPUT", "OUTPUT", "PARAMETER",
           "input_var", "output_var", "parameter_var", "parameters_from", "outputs_from",
           "variable_table", "dataclass_from"]

REAL, INTEGER, BOOLEAN, STRING = "Real", "Integer", "Boolean", "String"
INPUT, OUTPUT, PARAMETER = "input", "output", "parameter"
_TYPES = (REAL, INTEGER, BOOLEAN, STRING)
_CONVERT: Dict[str, Callable[[Any], Any]] = {REAL: float, INTEGER: int, BOOLEAN: bool, STRING: str}
_ZERO = {REAL: 0.0, INTEGER: 0, BOOLEAN: False, STRING: ""}



class Var(NamedTuple):
    """One FMU variable; the table order is the value-reference order."""

    name: str
    type: str                 #: "Real", "Integer", "Boolean" or "String"
    causality: str            #: "input", "output" or "parameter"
    variability: str          #: "continuous", "discrete", "fixed" (or "tunable")
    start: Any                #: start value; None for outputs (initial="calculated")
    unit: str                 #: unit symbol (Real only; "" otherwise)
    description: str
    #: outputs only: the inputs this output depends on directly at a
    #: communication point (ModelStructure/Outputs)
    depends_on: Optional[Tuple[str, ...]] = None
    #: outputs only: the knowns (inputs and parameters) the value after
    #: initialisation depends on (ModelStructure/InitialUnknowns);
    #: None = depends_on plus every parameter
    init_depends_on: Optional[Tuple[str, ...]] = None

    @property
    def initial(self) -> Optional[str]:
        """FMI 2.0 ``initial`` attribute (None: not written, as for inputs)."""
        return {INPUT: None, OUTPUT: "calculated", PARAMETER: "exact"}[self.causality]


def _default_variability(type_: str) -> str:
    return "continuous" if type_ == REAL else "discrete"


def input_var(name: str, unit: str, description: str, start: Any = None, type: str = REAL) -> Var:
    """An input; ``start`` defaults to 0 / False / ""."""
    start = _ZERO[type] if start is None else _CONVERT[type](start)
    return Var(name, type, INPUT, _default_variability(type), start, unit if type == REAL else "",
               description)


def output_var(name: str, unit: str, description: str, depends_on: Iterable[str],
               type: str = REAL, init_depends_on: Optional[Iterable[str]] = None) -> Var:
    """An output with ``initial="calculated"`` (no start value)."""
    return Var(name, type, OUTPUT, _default_variability(type), None, unit if type == REAL else "",
               description, tuple(depends_on),
               None if init_depends_on is None else tuple(init_depends_on))


def parameter_var(name: str, start: Any, unit: str, description: str, type: Optional[str] = None) -> Var:
    """A fixed parameter (``initial="exact"``)."""
    type = type or _type_of_value(start)
    return Var(name, type, PARAMETER, "fixed", _CONVERT[type](start), unit if type == REAL else "",
               description)


def _type_of_value(value: Any) -> str:
    if isinstance(value, bool):
        return BOOLEAN
    if isinstance(value, int):
        return INTEGER
    if isinstance(value, str):
        return STRING
    if isinstance(value, float):
        return REAL
    raise TypeError(f"no FMI type for value {value!r} of type {type(value).__name__}")


_ANNOTATION_TYPES = {"float": REAL, "int": INTEGER, "bool": BOOLEAN, "str": STRING,
                     float: REAL, int: INTEGER, bool: BOOLEAN, str: STRING}


def parameters_from(*dataclasses_: type) -> Tuple[Var, ...]:
    """One fixed parameter per :func:`components._params.param` field, in field
    order; type from the field annotation (float/int/bool/str), else from the
    default; unit and description from the field metadata."""
    out = []
    for cls in dataclasses_:
        for f in fields_with_meta(cls):
            if f.default is dataclasses.MISSING:
                raise TypeError(f"{cls.__name__}.{f.name} has no default value")
            type_ = _ANNOTATION_TYPES.get(f.type) or _type_of_value(f.default)
            md = f.metadata
            out.append(parameter_var(f.name, f.default, md["unit"], md["description"], type_))
    return tuple(out)


def outputs_from(named_tuple: type, spec: Mapping[str, tuple]) -> Tuple[Var, ...]:
    """Outputs in the field order of the component's result ``NamedTuple``.

    ``spec`` maps every field name to ``(type, unit, description, depends_on)``
    or ``(type, unit, description, depends_on, init_depends_on)``; a field
    missing from ``spec`` (or an extra key) is an error, so a new component
    output cannot silently stay unexposed.
    """
    fields = tuple(named_tuple._fields)
    if set(spec) != set(fields):
        missing = [f for f in fields if f not in spec]
        extra = [k for k in spec if k not in fields]
        raise TypeError(f"output spec for {named_tuple.__name__} does not match its fields: "
                        f"missing {missing}, unknown {extra}")
    out = []
    for name in fields:
        type_, unit, description, deps, *rest = spec[name]
        out.append(output_var(name, unit, description, deps, type_, rest[0] if rest else None))
    return tuple(out)


def variable_table(inputs: Sequence[Var], outputs: Sequence[Var], parameters: Sequence[Var]) -> Tuple[Var, ...]:
    """Concatenate and check a table: inputs, outputs, parameters (in this order)."""
    table = tuple(inputs) + tuple(outputs) + tuple(parameters)
    names = [v.name for v in table]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise TypeError(f"duplicate variable names {dup}")
    input_names = {v.name for v in table if v.causality == INPUT}
    known_names = input_names | {v.name for v in table if v.causality == PARAMETER}
    for v in table:
        if v.type not in _TYPES:
            raise TypeError(f"{v.name}: unknown type {v.type!r}")
        if not v.name.isidentifier() or v.name.startswith("_"):
            raise TypeError(f"{v.name!r}: variable names must be identifiers without a leading underscore")
        if not v.description:
            raise TypeError(f"{v.name}: missing description")
        if v.type == REAL and not v.unit:
            raise TypeError(f"{v.name}: a Real variable needs a unit")
        if v.causality == OUTPUT:
            if v.depends_on is None or not set(v.depends_on) <= input_names:
                raise TypeError(f"{v.name}: depends_on must list inputs, got {v.depends_on!r}")
            if v.init_depends_on is not None and not set(v.init_depends_on) <= known_names:
                raise TypeError(f"{v.name}: init_depends_on must list inputs/parameters, "
                                f"got {v.init_depends_on!r}")
        elif v.start is None:
            raise TypeError(f"{v.name}: inputs and parameters need a start value")
    return table


def dataclass_from(cls: type, values: Mapping[str, Any]):
    """Build a parameter dataclass from the FMU parameter values of its fields."""
    return cls(**{f.name: values[f.name] for f in fields_with_meta(cls)})
