"""XML helpers every part of the SSP package uses: the safe parser, one-line
messages (file, line, prefixed names), element names, numbers and package paths."""
from __future__ import annotations

import math
import posixpath
import re
from pathlib import Path
from typing import Any, List, Optional, Tuple
from urllib.parse import unquote, urlsplit

from lxml import etree

from .model import PREFIXES, SSC_NS, Source, SspError

__all__ = ["PARSER", "short_names", "read_source", "syntax_text", "parse_xml", "qname", "local_name",
           "located", "to_float", "to_positive", "resource_path", "annotation_children"]

#: no entity expansion, no network access, no huge trees
PARSER = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False)


def read_source(src: Source) -> Tuple[bytes, str]:
    """``(content, label)`` of a file path or of bytes (label ``"<bytes>"``)."""
    if isinstance(src, (bytes, bytearray)):
        return bytes(src), "<bytes>"
    path = Path(src)
    try:
        return path.read_bytes(), str(path)
    except OSError as exc:
        raise SspError(f"{path}: cannot read file ({exc.strerror or exc})") from None


def syntax_text(exc: etree.XMLSyntaxError) -> str:
    """``"line N: XML syntax error: ..."`` for a parser error."""
    line = exc.position[0] if exc.position else getattr(exc, "lineno", "?")
    msg = re.sub(r",? line \d+, column (\d+)$", r" (column \1)", exc.msg or str(exc))
    return f"line {line}: XML syntax error: {short_names(msg)}"


def parse_xml(data: bytes, label: str) -> etree._ElementTree:
    """Parse with :data:`PARSER`; :class:`SspError` naming ``label`` on a syntax error."""
    try:
        return etree.ElementTree(etree.fromstring(data, PARSER))
    except etree.XMLSyntaxError as exc:
        raise SspError(f"{label}: {syntax_text(exc)}") from None


def short_names(text: str) -> str:
    """Replace ``{namespace}`` by the usual prefix in libxml2 messages."""
    for ns, prefix in PREFIXES.items():
        text = text.replace("{%s}" % ns, prefix + ":")
    return " ".join(text.split())


def qname(ns: str, tag: str) -> str:
    """``{ns}tag``, lxml's qualified name."""
    return f"{{{ns}}}{tag}"


def local_name(el) -> str:
    """The tag without its namespace (``""`` for comments and processing instructions)."""
    return etree.QName(el).localname if isinstance(el.tag, str) else ""


def located(label: str, el) -> str:
    """``"<label>: line N"`` (the element's line), or ``label`` when unknown."""
    line = getattr(el, "sourceline", None)
    return f"{label}: line {line}" if line else label


def to_float(text: Optional[str], what: str) -> float:
    """``float(text)``; :class:`SspError` ``"<what>: <text> is not a number"``."""
    try:
        value = float(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise SspError(f"{what}: {text!r} is not a number") from None
    return value


def to_positive(text: Optional[str], what: str) -> float:
    """A positive finite number, else :class:`SspError` naming ``what``."""
    value = to_float(text, what)
    if not (math.isfinite(value) and value > 0.0):
        raise SspError(f"{what}: {text!r} is not a positive finite number")
    return value


def resource_path(uri: str, what: str) -> str:
    """A relative URI inside the package -> normalised POSIX path."""
    parts = urlsplit(uri)
    if parts.scheme or parts.netloc:
        raise SspError(f"{what}: source {uri!r} is an absolute URI; only paths relative "
                       "to the SSD are supported")
    if parts.fragment or parts.query:
        raise SspError(f"{what}: source {uri!r} with a fragment or query is not supported")
    path = unquote(parts.path)
    norm = posixpath.normpath(path)
    if not path or norm.startswith("../") or norm == ".." or norm.startswith("/"):
        raise SspError(f"{what}: source {uri!r} points outside the package")
    return norm


def annotation_children(annotations_el, type_: str) -> List[Any]:
    """Child elements of every ``ssc:Annotation`` of the given type."""
    out = []
    if annotations_el is None:
        return out
    for ann in annotations_el.findall(qname(SSC_NS, "Annotation")):
        if ann.get("type") == type_:
            out.extend(ch for ch in ann if isinstance(ch.tag, str))
    return out

