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


def model_exchange_only(src: Path, dst: Path) -> Path:
    """A copy of a Reference-FMU without its CoSimulation element (the
    binaries implement both): an FMU that offers model exchange only."""
    import re
    with zipfile.ZipFile(src) as z:
        files = {n: z.read(n) for n in z.namelist()}
    xml = files["modelDescription.xml"].decode()
    if "</CoSimulation>" in xml:
        xml, n = re.subn(r"<CoSimulation.*?</CoSimulation>", "", xml, count=1, flags=re.S)
    else:
        xml, n = re.subn(r"<CoSimulation[^>]*/>", "", xml, count=1, flags=re.S)
    assert n == 1 and "<ModelExchange" in xml, src
    files["modelDescription.xml"] = xml.encode()
    with zipfile.ZipFile(dst, "w") as z:
        for name, data in files.items():
            z.writestr(name, data)
    return dst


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


# ---------------------------------------------------------------- small FMUs (pythonfmu)
LIN = '''
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment

C, V = Fmi2Causality, Fmi2Variability


class Lin(Fmi2Slave):
    """After each step: y = k u + c; iy = 2 iu; by = not bu; ey = eu (an
    Enumeration Mode low=1/mid=2/high=3 once patched)."""
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.1)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k, self.c, self.u, self.y = 1.0, 0.0, 0.0, 0.0
        self.iu, self.iy, self.bu, self.by, self.eu, self.ey = 0, 0, False, True, 1, 1
        self.register_variable(Real("k", causality=C.parameter, variability=V.tunable))
        self.register_variable(Real("c", causality=C.parameter, variability=V.tunable))
        self.register_variable(Real("u", causality=C.input))
        self.register_variable(Integer("iu", causality=C.input))
        self.register_variable(Boolean("bu", causality=C.input))
        self.register_variable(Integer("eu", causality=C.input))
        self.register_variable(Real("y", causality=C.output))
        self.register_variable(Integer("iy", causality=C.output))
        self.register_variable(Boolean("by", causality=C.output))
        self.register_variable(Integer("ey", causality=C.output))

    def do_step(self, t, h):
        self.y = self.k * self.u + self.c
        self.iy, self.by, self.ey = 2 * self.iu, not self.bu, self.eu
        return True
'''

RAMP = '''
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment


class Ramp(Fmi2Slave):
    """After each step: t_out = the step's end time, n = steps taken, odd = n is odd."""
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.1)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.t_out, self.n, self.odd = 0.0, 0, False
        self.register_variable(Real("t_out", causality=Fmi2Causality.output))
        self.register_variable(Integer("n", causality=Fmi2Causality.output))
        self.register_variable(Boolean("odd", causality=Fmi2Causality.output))

    def do_step(self, t, h):
        self.t_out, self.n = t + h, self.n + 1
        self.odd = self.n % 2 == 1
        return True
'''

GAIN = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment

C, V = Fmi2Causality, Fmi2Variability


class Gain(Fmi2Slave):
    """y = k u + c at every get, from the input as set (a direct feedthrough
    at the communication point, as a Modelica export has it)."""
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.1)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k, self.c, self.u = 1.0, 0.0, 0.0
        self.register_variable(Real("k", causality=C.parameter, variability=V.tunable))
        self.register_variable(Real("c", causality=C.parameter, variability=V.tunable))
        self.register_variable(Real("u", causality=C.input))
        self.register_variable(Real("y", causality=C.output, getter=lambda: self.k * self.u + self.c))

    def do_step(self, t, h):
        return True
'''

MODE_TYPE = ('<TypeDefinitions><SimpleType name="Mode"><Enumeration>'
             '<Item name="low" value="1"/><Item name="mid" value="2"/><Item name="high" value="3"/>'
             '</Enumeration></SimpleType></TypeDefinitions>')


def patch_model_description(fmu: Path, edit) -> None:
    """Rewrite modelDescription.xml inside an FMU with ``edit(text) -> text``."""
    with zipfile.ZipFile(fmu) as z:
        members = {n: z.read(n) for n in z.namelist()}
    members["modelDescription.xml"] = edit(members["modelDescription.xml"].decode()).encode()
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        for n, data in members.items():
            z.writestr(n, data)


def patch_enumeration(fmu: Path, names) -> None:
    """Turn the Integer variables ``names`` of an FMU into Enumerations of type Mode."""
    import re

    def edit(xml: str) -> str:
        for name in names:
            xml = re.sub(rf'(<ScalarVariable[^>]*name="{name}"[^>]*>\s*)<Integer([^/]*)/>',
                         rf'\1<Enumeration declaredType="Mode"\2/>', xml)
        for anchor in ("<LogCategories", "<DefaultExperiment", "<ModelVariables"):
            if anchor in xml:
                return xml.replace(anchor, MODE_TYPE + anchor, 1)
        raise AssertionError(f"{fmu.name}: no place for TypeDefinitions")
    patch_model_description(fmu, edit)


def build_small_fmus(src: Path, out: Path) -> Dict[str, Path]:
    """``{"Lin": ..., "Ramp": ..., "Gain": ..., "LinEnum": ...}``: the FMUs above (LinEnum:
    Lin with eu and ey Enumerations of type Mode)."""
    from pythonfmu import FmuBuilder
    fmus = {}
    for name, text in (("Lin", LIN), ("Ramp", RAMP), ("Gain", GAIN)):
        (src / f"{name.lower()}.py").write_text(text)
        fmus[name] = Path(FmuBuilder.build_FMU(src / f"{name.lower()}.py", dest=out))
    enum = out / "enum"
    enum.mkdir()
    fmus["LinEnum"] = Path(FmuBuilder.build_FMU(src / "lin.py", dest=enum))
    patch_enumeration(fmus["LinEnum"], ("eu", "ey"))
    return fmus
