"""The generated variable tables of ``docs/fmus.md``, read from the built FMUs.

``python -m tfcosim.build.fmudoc`` rebuilds the four FMUs into a temporary folder
and rewrites each table between its BEGIN/END markers from the FMU's
``modelDescription.xml`` (what an importer sees); a test checks that the
committed document is up to date.
"""
from __future__ import annotations

from pathlib import Path
from typing import Dict, Iterable, Mapping, Optional, Tuple
from xml.etree import ElementTree as ET

from tfcosim.build.builder import build_fmus
from tfcosim.build.modeldesc import read_model_description_bytes

__all__ = ["variables_markdown", "update_fmus_doc", "main"]


def _md_escape(text: str) -> str:
    return text.replace("|", "\\|")


def variables_markdown(fmu_path) -> str:
    """Markdown table of the variables of an FMU, read from its
    ``modelDescription.xml`` (what an importer sees)."""
    root = ET.fromstring(read_model_description_bytes(fmu_path))
    svs = root.findall("./ModelVariables/ScalarVariable")
    deps: Dict[int, str] = {}
    for u in root.findall("./ModelStructure/Outputs/Unknown"):
        idx = [int(i) for i in (u.get("dependencies") or "").split()]
        deps[int(u.get("index"))] = ", ".join(svs[i - 1].get("name") for i in idx) or "none"
    lines = [f"`{root.get('modelName')}`: {_md_escape(root.get('description', ''))}",
             "",
             "| vr | name | causality | type | variability | start | unit | direct dependencies | description |",
             "|---:|---|---|---|---|---|---|---|---|"]
    for i, sv in enumerate(svs, start=1):
        typ = sv[0]
        start = typ.get("start")
        if start is None:
            start = "(calculated)"
        elif typ.tag == "String":
            start = f'"{start}"'
        lines.append("| {vr} | `{name}` | {c} | {t} | {var} | {s} | {u} | {d} | {desc} |".format(
            vr=sv.get("valueReference"), name=sv.get("name"), c=sv.get("causality"), t=typ.tag,
            var=sv.get("variability"), s=start, u=typ.get("unit", ""), d=deps.get(i, ""),
            desc=_md_escape(sv.get("description", ""))))
    return "\n".join(lines) + "\n"


def _markers(model_identifier: str) -> Tuple[str, str]:
    return (f"<!-- BEGIN GENERATED {model_identifier} (python -m tfcosim.build.fmudoc) -->",
            f"<!-- END GENERATED {model_identifier} -->")


def update_fmus_doc(text: str, fmu_paths: Mapping[str, Path]) -> str:
    """Replace the generated variable table of every FMU in ``text`` (the
    content of ``docs/fmus.md``) between its BEGIN/END markers."""
    for mi, path in fmu_paths.items():
        begin, end = _markers(mi)
        i, j = text.find(begin), text.find(end)
        if i < 0 or j < i:
            raise ValueError(f"markers for {mi} missing in the document: {begin!r} ... {end!r}")
        text = text[:i + len(begin)] + "\n" + variables_markdown(path) + text[j:]
    return text


def main(argv: Optional[Iterable[str]] = None) -> int:
    """Rebuild the FMUs into a temporary folder and rewrite ``docs/fmus.md``."""
    import tempfile

    doc = Path(__file__).resolve().parents[2] / "docs" / "fmus.md"
    with tempfile.TemporaryDirectory(prefix="tfcosim_doc_") as tmp:
        paths = build_fmus(tmp)
        doc.write_text(update_fmus_doc(doc.read_text(), paths))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
