"""The SSP data model: what an SSP 1.0 or 2.0 package says, as plain data (no XML here).

:func:`tfcosim.ssp.read.read_ssp` returns a :class:`SystemDescription`
(components with their connectors, connections, typed parameter values,
step sizes, experiment); the master, the engines and the writers read it.
Also here: the namespaces and MIME types of SSP 1.0 and the OSP
annotations, the names every module of the package shares, and
:class:`SspError`, the one-line error every SSP problem raises.
"""
from __future__ import annotations

import dataclasses
import os
import posixpath
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

from ..util.errors import BadInput
from ..util.paths import SSP_SOURCES, package_dir

__all__ = [
    "PathLike", "Source", "SSD_NS", "SSC_NS", "SSV_NS", "SSM_NS", "SSB_NS", "OSP_NS",
    "OSP_ANNOTATION_TYPE", "OSP_SYSTEM_STRUCTURE_NS", "FMU_MIME", "PARAMETER_SET_MIME",
    "PARAMETER_MAPPING_MIME", "SSD_NAME", "DEFAULT_PARAMETER_SET", "SOURCE_DIR", "SOURCE_SSD",
    "PREFIXES", "VALUE_TYPES", "TYPE_FAMILY", "type_family", "SOURCE_KINDS", "SINK_KINDS", "BASE_UNITS",
    "SspError", "ConnectorDesc", "ComponentDesc", "ConnectionDesc", "SystemPort", "SystemDescription",
]

PathLike = Union[str, "os.PathLike[str]"]
Source = Union[PathLike, bytes]

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSM_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
SSB_NS = "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary"
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OSP_ANNOTATION_TYPE = "com.opensimulationplatform"
OSP_SYSTEM_STRUCTURE_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
FMU_MIME = "application/x-fmu-sharedlibrary"
PARAMETER_SET_MIME = "application/x-ssp-parameter-set"
PARAMETER_MAPPING_MIME = "application/x-ssp-parameter-mapping"
SSD_NAME = "SystemStructure.ssd"
#: parameter_set name meaning "the package's own bindings, nothing on top"
DEFAULT_PARAMETER_SET = "default"

#: The committed sources (``ssp/`` at the repository root; installed as ``tfcosim_ssp_sources``).
SOURCE_DIR = package_dir(SSP_SOURCES)
SOURCE_SSD = "terrain_following.ssd"

#: namespace -> the prefix SSP tools (and libcosim, literally) expect
PREFIXES = {SSD_NS: "ssd", SSC_NS: "ssc", SSV_NS: "ssv", SSM_NS: "ssm", SSB_NS: "ssb",
            OSP_NS: "osp"}
VALUE_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary",
               # SSP 2.0 adds the sized types of FMI 3.0
               "Float64", "Float32", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")
#: SSP 2.0's sized types -> the SSP 1.0 type they are a kind of (the others map to themselves)
TYPE_FAMILY = {"Float64": "Real", "Float32": "Real", **{t: "Integer" for t in VALUE_TYPES[8:]}}


def type_family(type_: Optional[str]) -> Optional[str]:
    """``Real`` for Real/Float64/Float32, ``Integer`` for Integer and the sized
    integers, the type itself otherwise (None stays None)."""
    return TYPE_FAMILY.get(type_, type_)
#: connector kinds a connection may start at, and end at
SOURCE_KINDS = ("output", "calculatedParameter")
SINK_KINDS = ("input", "parameter")
#: the SI base units of ``ssc:BaseUnit``, in the order of the exponent tuples
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


class SspError(BadInput):
    """An SSP input is malformed or inconsistent; the message is one line."""


@dataclasses.dataclass(frozen=True)
class ConnectorDesc:
    """One ``ssd:Connector``; ``type`` is None when the SSD leaves it to the FMU."""

    name: str
    kind: str                      # input / output / parameter / calculatedParameter / inout
    type: Optional[str]            # Real / Integer / Boolean / String / Enumeration / Binary
    unit: Optional[str] = None     # Real only


@dataclasses.dataclass
class ComponentDesc:
    """One ``ssd:Component`` (an FMU) with its connectors and step-size hint."""

    name: str
    source: str                    # path inside the archive, POSIX, e.g. resources/X.fmu
    type: str                      # MIME type
    step_size: Optional[float]     # osp:StepSizeHint, s
    connectors: List[ConnectorDesc]
    description: Optional[str] = None

    def connector(self, name: str) -> ConnectorDesc:
        for c in self.connectors:
            if c.name == name:
                return c
        raise KeyError(f"component {self.name!r} has no connector {name!r}")

    @property
    def model_name(self) -> str:
        """File stem of the source (the FMU model identifier by convention)."""
        return posixpath.splitext(posixpath.basename(self.source))[0]


@dataclasses.dataclass(frozen=True)
class ConnectionDesc:
    """Directed connection, always from the output (start) to the input (end)."""

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str
    factor: float = 1.0            # unit conversion, then ssc:LinearTransformation: y = factor * x + offset
    offset: float = 0.0
    #: None, or (kind, ((source, target), ...)) of a Boolean / Integer / Enumeration (item names)
    #: mapping transformation; values it does not list pass unchanged
    mapping: Optional[tuple] = None
    #: a connection on the way converts units (its factor and offset include the conversion)
    unit_conversion: bool = False


@dataclasses.dataclass
class SystemPort:
    """A connector of a system (the top one or a nested one, by its
    hierarchical name ``inner.u``): an input or parameter that nothing inside
    the SSD drives, with the component variables it feeds (``targets``:
    ``(component, variable, factor, offset, mapping)``), or an output with the
    component output it shows (``source``, the same form)."""

    name: str
    kind: str
    type: Optional[str]
    unit: Optional[str] = None
    targets: List[tuple] = dataclasses.field(default_factory=list)
    source: Optional[tuple] = None


@dataclasses.dataclass
class SystemDescription:
    """A whole SSP system: components, connections, parameter values, experiment."""

    name: str
    components: List[ComponentDesc]
    connections: List[ConnectionDesc]
    #: (component, variable) -> value (float / int / bool / str / bytes)
    parameters: Dict[Tuple[str, str], Any]
    base_step: Optional[float]
    start_time: float
    stop_time: Optional[float]
    #: Directory the SSP is unpacked in; component sources are relative to it.
    extract_dir: Path
    ssd_path: Optional[Path] = None
    #: unit name -> (exponents of kg, m, s, A, K, mol, cd, rad; factor; offset)
    units: Dict[str, Tuple[Tuple[int, ...], float, float]] = dataclasses.field(default_factory=dict)
    #: (component, variable) -> file or element the final value came from
    parameter_sources: Dict[Tuple[str, str], str] = dataclasses.field(default_factory=dict)
    #: what was read with a caveat (schema deviations, parameters matching no connector, ...)
    warnings: List[str] = dataclasses.field(default_factory=list)
    description: Optional[str] = None
    #: the connectors of the systems (hierarchical name -> SystemPort): undriven inputs and
    #: parameters, and outputs
    ports: Dict[str, SystemPort] = dataclasses.field(default_factory=dict)
    #: (system connector's hierarchical name) -> value bound to it (already passed on to its targets)
    port_values: Dict[str, Any] = dataclasses.field(default_factory=dict)
    #: hierarchical names of every system connector (ports or not)
    system_connectors: List[str] = dataclasses.field(default_factory=list)
    #: where the base step came from: "osp:FixedStepAlgorithm", "oms:FixedStepMaster", ... or None
    base_step_source: Optional[str] = None

    def component(self, name: str) -> ComponentDesc:
        for c in self.components:
            if c.name == name:
                return c
        raise KeyError(f"no component {name!r} in system {self.name!r}")

    def component_path(self, name: str) -> Path:
        """Filesystem path of a component's FMU (inside :attr:`extract_dir`)."""
        return self.extract_dir.joinpath(*self.component(name).source.split("/"))

    def component_parameters(self, name: str) -> Dict[str, Any]:
        """``{variable: value}`` of the parameters bound for one component."""
        return {v: val for (c, v), val in self.parameters.items() if c == name}

