"""SSP 1.0 layer: validate, read, pack and translate System Structure Packages.

Everything here works on plain files and returns plain data; nothing imports
FMI libraries. One module per concern:

- :mod:`~tfcosim.ssp.model`: the data model (:class:`SystemDescription`,
  :class:`ComponentDesc`, :class:`ConnectorDesc`, :class:`ConnectionDesc`),
  the namespaces, :class:`SspError`. No XML library.
- :mod:`~tfcosim.ssp.schema`: :func:`validate_ssd`, :func:`validate_ssv`,
  :func:`validate_ssm`, XSD validation against the official SSP 1.0 and 2.0 schemas
  shipped with ``pyssp-standard`` (:data:`SCHEMA_DIR`); one-line errors.
- :mod:`~tfcosim.ssp.read`: :func:`read_ssp` reads any SSP 1.0 archive,
  unpacked directory or bare ``.ssd`` into a :class:`SystemDescription`
  (components, connectors, connections, typed parameter values, step
  sizes, experiment); :func:`list_parameter_sets`. It uses
  :mod:`~tfcosim.ssp.package` (unpacking) and :mod:`~tfcosim.ssp.params`
  (parameter sets, mappings, bindings).
- :mod:`~tfcosim.ssp.pack`: :func:`pack_ssp`, :func:`build_ssp` write a
  ``.ssp`` archive deterministically and atomically.
- :mod:`~tfcosim.ssp.osp`: :func:`write_osp_system_structure`, the
  equivalent libcosim ``OspSystemStructure.xml`` (with any parameter set as
  initial values), and its validation.
- :mod:`~tfcosim.ssp.compat`: :func:`engine_compatibility_issues`, static
  checks for the literal forms libcosim's SSP parser and OMSimulator need.

Every problem with an input raises :class:`SspError`, a ``ValueError`` whose
message is one line naming the file, the element and the offending value.

The names below are importable from ``tfcosim.ssp`` itself. They are loaded
on first use, so importing the data model does not import lxml or compile
the schemas.
"""
from __future__ import annotations

from ..util.lazy import lazy_attributes


from .model import (DEFAULT_PARAMETER_SET, FMU_MIME, OSP_ANNOTATION_TYPE, OSP_NS, OSP_SYSTEM_STRUCTURE_NS,
                    PARAMETER_MAPPING_MIME, PARAMETER_SET_MIME, SOURCE_DIR, SOURCE_SSD, SSB_NS, SSC_NS,
                    SSD_NAME, SSD_NS, SSM_NS, SSV_NS, ComponentDesc, ConnectionDesc, ConnectorDesc, PathLike,
                    Source, SspError, SystemDescription)

__all__ = [
    "SCHEMA_DIR", "SOURCE_DIR", "SSD_NS", "SSC_NS", "SSV_NS", "SSM_NS", "OSP_NS",
    "OSP_ANNOTATION_TYPE", "OSP_SYSTEM_STRUCTURE_NS", "FMU_MIME", "SSD_NAME",
    "DEFAULT_PARAMETER_SET",
    "SspError", "ConnectorDesc", "ComponentDesc", "ConnectionDesc", "SystemDescription",
    "validate_ssd", "validate_ssv", "validate_ssm", "pack_ssp", "build_ssp",
    "source_files", "read_ssp", "list_parameter_sets", "write_osp_system_structure",
    "osp_system_structure_xsd", "validate_osp_system_structure",
    "engine_compatibility_issues",
    "SSB_NS", "PARAMETER_SET_MIME", "PARAMETER_MAPPING_MIME", "SOURCE_SSD", "PathLike", "Source",
]

#: public name -> the submodule that defines it (imported on first access)
_LAZY = {
    "SCHEMA_DIR": "schema", "validate_ssd": "schema", "validate_ssv": "schema", "validate_ssm": "schema",
    "read_ssp": "read", "list_parameter_sets": "read",
    "pack_ssp": "pack", "build_ssp": "pack", "source_files": "pack",
    "write_osp_system_structure": "osp", "osp_system_structure_xsd": "osp",
    "validate_osp_system_structure": "osp",
    "engine_compatibility_issues": "compat",
}


__getattr__, __dir__ = lazy_attributes(__name__, _LAZY, globals(), _LAZY)
