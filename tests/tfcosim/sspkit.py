"""Helpers for tests that run SSPs the project did not generate: the Modelica
Reference-FMUs built from a source checkout, and SSP archives written from
raw SSD text (any SSP version, nested systems, system connectors).

The Reference-FMUs come from a checkout of ``modelica/Reference-FMUs``
named by ``$REFERENCE_FMUS_SRC``; they are built with CMake once per
session and FMI version. Without a checkout, CMake or a C compiler the
tests that need them are skipped with the reason.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path
from typing import Dict, Mapping, Optional, Union

SSD1 = "http://ssp-standard.org/SSP1/SystemStructureDescription"
NAMESPACES = ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
              'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
              'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
              'xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping" '
              'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"')


def reference_fmus_unavailable() -> Optional[str]:
    """None when the Reference-FMUs can be built here, else why not."""
    src = os.environ.get("REFERENCE_FMUS_SRC")
    if not src:
        return "REFERENCE_FMUS_SRC (a checkout of modelica/Reference-FMUs) is not set"
    if not (Path(src) / "CMakeLists.txt").is_file():
        return f"REFERENCE_FMUS_SRC={src} has no CMakeLists.txt"
    if shutil.which("cmake") is None or (shutil.which("cc") is None and shutil.which("gcc") is None):
        return "cmake or a C compiler is missing"
    return None


def build_reference_fmus(version: int, out: Path) -> Dict[str, Path]:
    """Build the Reference-FMUs for FMI ``version`` (2 or 3) into ``out``;
    ``{model name: .fmu}``."""
    src = Path(os.environ["REFERENCE_FMUS_SRC"])
    build = out / f"build{version}"
    # Debian's gcc flags a strncpy in the sources (-Werror in their CMake files)
    subprocess.run(["cmake", "-S", str(src), "-B", str(build), f"-DFMI_VERSION={version}",
                    "-DCMAKE_BUILD_TYPE=Release", "-DCMAKE_C_FLAGS=-Wno-error=stringop-truncation"],
                   check=True, capture_output=True, timeout=600)
    subprocess.run(["cmake", "--build", str(build), "-j2"], check=True, capture_output=True, timeout=1200)
    return {p.stem: p for p in sorted((build / "fmus").glob("*.fmu"))}


def ssd(body: str, name: str = "sys", version: str = "1.0", experiment: str = "") -> str:
    """An SSD document around ``body`` (the content of the top ssd:System)."""
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<ssd:SystemStructureDescription version="{version}" name="{name}" {NAMESPACES}>'
            f'<ssd:System name="{name}">{body}</ssd:System>{experiment}'
            f'</ssd:SystemStructureDescription>\n')


def component(name: str, fmu: str, connectors: str = "", extra: str = "") -> str:
    """An FMU component ``resources/<fmu>.fmu`` with connector XML and more (bindings)."""
    conn = f"<ssd:Connectors>{connectors}</ssd:Connectors>" if connectors else ""
    return (f'<ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" '
            f'source="resources/{fmu}.fmu">{conn}{extra}</ssd:Component>')


def connector(name: str, kind: str, type_: str = "Real", attrs: str = "") -> str:
    return f'<ssd:Connector name="{name}" kind="{kind}"><ssc:{type_}{(" " + attrs) if attrs else ""}/></ssd:Connector>'


def connection(a: Optional[str], x: str, b: Optional[str], y: str, inner: str = "") -> str:
    """A connection; ``None`` leaves ``startElement``/``endElement`` out (a system connector)."""
    se = f' startElement="{a}"' if a is not None else ""
    ee = f' endElement="{b}"' if b is not None else ""
    return f'<ssd:Connection{se} startConnector="{x}"{ee} endConnector="{y}">{inner}</ssd:Connection>'


def write_ssp(path: Path, ssd_text: str, files: Mapping[str, Union[Path, bytes, str]]) -> Path:
    """A zip with ``SystemStructure.ssd`` and ``files`` (archive name -> file or content)."""
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("SystemStructure.ssd", ssd_text)
        for name, what in files.items():
            if isinstance(what, Path):
                z.write(what, name)
            else:
                z.writestr(name, what)
    return path
