"""Parameter declaration helpers shared by every component.

Each component keeps its coefficients in one frozen dataclass. Every field is
declared with :func:`param`, which stores the unit, a one-line description and
the source of the value in the field metadata. The FMU build reads that
metadata to write units and descriptions into ``modelDescription.xml``, so the
table here is the single place where a coefficient is defined.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Iterator

__all__ = ["param", "fields_with_meta", "ParameterError", "check_finite",
           "check_positive", "check_range"]


class ParameterError(ValueError):
    """A parameter value is outside its admissible set.

    The message always names the parameter and the offending value, so that
    FMU wrappers and the command line can pass it on unchanged.
    """

    def __init__(self, name: str, value: Any, requirement: str):
        self.name = name
        self.value = value
        super().__init__(f"parameter {name}={value!r} is invalid: {requirement}")


def param(default: Any, unit: str, description: str, source: str = "") -> Any:
    """Declare a dataclass field with unit, description and source metadata.

    Parameters
    ----------
    default : float, int, bool or str
        Default value, in SI units (degrees only where ``unit == "deg"``).
    unit : str
        Unit symbol as written into the FMU ``UnitDefinitions`` (``"1"`` for
        dimensionless, ``""`` for strings/booleans).
    description : str
        One line for the modelDescription and the parameter table.
    source : str
        Where the value comes from (paper table, reference, or reasoning).
    """
    return dataclasses.field(default=default, metadata={
        "unit": unit, "description": description, "source": source})


def fields_with_meta(cls_or_obj) -> Iterator[dataclasses.Field]:
    """Iterate over the dataclass fields declared with :func:`param`."""
    for f in dataclasses.fields(cls_or_obj):
        if "unit" in f.metadata:
            yield f


def check_finite(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(name, value, "must be a finite number")


def check_positive(name: str, value: float) -> None:
    check_finite(name, value)
    if value <= 0:
        raise ParameterError(name, value, "must be > 0")


def check_range(name: str, value: float, lo: float, hi: float,
                lo_open: bool = True, hi_open: bool = True) -> None:
    check_finite(name, value)
    bad_lo = value <= lo if lo_open else value < lo
    bad_hi = value >= hi if hi_open else value > hi
    if bad_lo or bad_hi:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise ParameterError(name, value, f"must lie in {lb}{lo}, {hi}{rb}")
