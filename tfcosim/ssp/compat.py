"""Static checks for the forms libcosim's SSP parser and OMSimulator need beyond the XSD.

:func:`engine_compatibility_issues` reads an SSD as text and lists, one line
each, what those engines would misread or refuse (literal namespace
prefixes, untyped connectors, system-level bindings, missing step sizes).
"""
from __future__ import annotations

from typing import List

from lxml import etree

from .model import OSP_ANNOTATION_TYPE, PREFIXES, SSC_NS, SSD_NS, VALUE_TYPES, Source
from .xmltools import annotation_children, local_name, parse_xml, qname, read_source

__all__ = ["engine_compatibility_issues"]


def engine_compatibility_issues(path_or_bytes: Source) -> List[str]:
    """Forms libcosim's SSP parser and OMSimulator need beyond the XSD.

    libcosim reads the SSD with boost::property_tree and matches *prefixed
    names* literally (``ssd:Component``, ``ssc:Real``, ``osp:StepSizeHint``,
    ``ssv:Parameter``), applies only component-level parameter bindings with
    bare names (system-level bindings and ``prefix`` are ignored), needs a
    type element on every connector, needs ``osp:FixedStepAlgorithm`` in the
    DefaultExperiment unless a step size is passed, and cannot handle
    Enumeration/Binary values. OMSimulator drops components without an
    explicit ``type``. Returns one line per problem; empty if none.
    """
    data, label = read_source(path_or_bytes)
    root = parse_xml(data, label).getroot()
    issues: List[str] = []

    def at(el) -> str:
        return f"line {el.sourceline}"

    for el in root.iter():
        if not isinstance(el.tag, str):
            continue
        ns = etree.QName(el).namespace
        want = PREFIXES.get(ns)
        if want and el.prefix != want:
            issues.append(f"{at(el)}: element {local_name(el)} uses prefix {el.prefix!r}; "
                          f"libcosim matches the literal prefix '{want}:'")
    system = root.find(qname(SSD_NS, "System"))
    for el in system.findall(f"{qname(SSD_NS, 'Elements')}/*") if system is not None else []:
        if local_name(el) != "Component":
            issues.append(f"{at(el)}: libcosim treats every ssd:Elements child as a component "
                          f"({local_name(el)} found)")
            continue
        name = el.get("name")
        if el.get("type") is None:
            issues.append(f"{at(el)}: component {name!r} has no explicit type attribute "
                          "(OMSimulator drops it)")
        for ce in el.findall(f"{qname(SSD_NS, 'Connectors')}/{qname(SSD_NS, 'Connector')}"):
            te = [ch for ch in ce if isinstance(ch.tag, str)
                  and etree.QName(ch).namespace == SSC_NS and local_name(ch) in VALUE_TYPES]
            if not te:
                issues.append(f"{at(ce)}: connector {name}.{ce.get('name')} has no type element "
                              "(libcosim rejects it)")
            elif local_name(te[0]) in ("Enumeration", "Binary"):
                issues.append(f"{at(ce)}: connector {name}.{ce.get('name')} is "
                              f"{local_name(te[0])} (libcosim cannot handle it)")
        for be in el.findall(f"{qname(SSD_NS, 'ParameterBindings')}/{qname(SSD_NS, 'ParameterBinding')}"):
            if be.get("prefix"):
                issues.append(f"{at(be)}: component {name!r} binding prefix is ignored by libcosim")
        hints = [ch for ch in annotation_children(el.find(qname(SSD_NS, "Annotations")),
                                                   OSP_ANNOTATION_TYPE)
                 if local_name(ch) == "StepSizeHint"]
        if not hints:
            issues.append(f"{at(el)}: component {name!r} has no osp:StepSizeHint "
                          "(libcosim steps it at the base step)")
    if system is not None and system.find(qname(SSD_NS, "ParameterBindings")) is not None:
        issues.append(f"{at(system)}: system-level ParameterBindings are ignored by libcosim")
    for ce in system.iter(qname(SSD_NS, "Connection")) if system is not None else []:
        if ce.get("startElement") is None or ce.get("endElement") is None:
            issues.append(f"{at(ce)}: connection without startElement/endElement "
                          "(libcosim needs both)")
    exp = root.find(qname(SSD_NS, "DefaultExperiment"))
    algs = []
    if exp is not None:
        for ch in annotation_children(exp.find(qname(SSD_NS, "Annotations")), OSP_ANNOTATION_TYPE):
            if local_name(ch) == "Algorithm":
                if ch.attrib:
                    issues.append(f"{at(ch)}: osp:Algorithm must have no attributes "
                                  "(libcosim reads them as algorithms)")
                algs.extend(a for a in ch if isinstance(a.tag, str))
    if not any(local_name(a) == "FixedStepAlgorithm" and a.get("baseStepSize") for a in algs):
        issues.append("DefaultExperiment has no osp:Algorithm/osp:FixedStepAlgorithm "
                      "baseStepSize (libcosim's SSP loader crashes without a step size)")
    return issues
