"""Helpers for tests that run OMSimulator's command line (optional).

OMSimulator is found from ``$OMSIMULATOR`` (the executable) or on PATH;
without it the tests that need it are skipped with the reason.
docs/ssp.md ("OMSimulator") says how it was built here.

What OMSimulator's SSD import needs beyond the standard, and what
:func:`ssp_for_omsimulator` therefore writes into a copy of an SSP:

* the top system must carry OMSimulator's own annotation
  (``org.openmodelica`` ``oms:SimulationInformation`` with a master); without
  it the import fails with ``[NewSystem] internal error``;
* a component must not have ``ssd:Annotations`` (schema-valid SSP 1.0, e.g.
  the OSP step hints): ``Wrong xml schema detected. Unexpected tag
  "ssd:Annotations"``. OMSimulator steps every component with one step size.

OMSimulator exits with 0 even when the import, the initialisation or the
run failed; :func:`run_omsimulator` reports the ``error:`` lines it logged.
"""
from __future__ import annotations

import csv
import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Tuple

import numpy as np

OMS_ANNOTATION = (
    '<ssd:Annotations><ssc:Annotation type="org.openmodelica"><oms:Annotations '
    'xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd">'
    '<oms:SimulationInformation><oms:FixedStepMaster description="oms-ma" stepSize="{step!r}"/>'
    '</oms:SimulationInformation></oms:Annotations></ssc:Annotation></ssd:Annotations>')


def omsimulator_unavailable() -> Optional[str]:
    """None when an OMSimulator executable is found, else why not."""
    exe = os.environ.get("OMSIMULATOR")
    if exe:
        if not (Path(exe).is_file() and os.access(exe, os.X_OK)):
            return f"OMSIMULATOR={exe} is not an executable file"
        return None
    if shutil.which("OMSimulator") is None:
        return ("OMSimulator not found: set OMSIMULATOR to its executable or put it on PATH "
                "(docs/ssp.md, 'OMSimulator', says how to build it)")
    return None


def omsimulator() -> str:
    return os.environ.get("OMSIMULATOR") or shutil.which("OMSimulator")


def run_omsimulator(model: Path, workdir: Path, stop: float, step: Optional[float] = None,
                    extra: Tuple[str, ...] = ()) -> Tuple[Optional[Path], List[str], str]:
    """Run ``OMSimulator model`` (an .fmu or .ssp) in ``workdir``: the result
    CSV (None if none was written), the ``error:`` lines of its log, the log."""
    workdir.mkdir(parents=True, exist_ok=True)
    result = workdir / "oms_res.csv"
    args = [omsimulator(), str(model), "--startTime=0", f"--stopTime={stop!r}",
            f"--resultFile={result.name}", f"--tempDir={workdir / 'tmp'}", *extra]
    if step is not None:
        args.append(f"--stepSize={step!r}")
    proc = subprocess.run(args, cwd=workdir, capture_output=True, text=True, timeout=900)
    log = proc.stdout + proc.stderr
    errors = [line for line in log.splitlines() if line.startswith("error:")]
    if proc.returncode != 0:
        errors.append(f"exit code {proc.returncode}")
    return (result if result.is_file() else None), errors, log


def read_omsimulator_csv(path: Path, prefix: str = "", row: str = "first") -> Dict[str, np.ndarray]:
    """Columns of an OMSimulator result CSV by name (``prefix`` stripped), one
    row per time. OMSimulator writes each communication point twice: after
    the components' step (their inputs as the step used them) and after it
    updated the inputs (inputs and system connectors take the new values);
    the stop time four times, the last two after a further update. ``row``
    "first" is what the components output after their step (what a master's
    results hold), "last" the values after the last update. A name that
    appears twice (an FMU's own ``time`` beside the master's) keeps its
    first column."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    head = [h.strip().strip('"') for h in rows[0]]
    data = np.array([[float(x) for x in r] for r in rows[1:]])
    t = data[:, 0]
    keep = np.r_[True, t[1:] != t[:-1]] if row == "first" else np.r_[t[1:] != t[:-1], True]
    cols: Dict[str, np.ndarray] = {}
    for i, h in enumerate(head):
        name = h[len(prefix):] if prefix and h.startswith(prefix) else h
        cols.setdefault(name, data[keep, i])
    return cols


def ssp_for_omsimulator(src: Path, dst: Path, step: float, fmus: Optional[Mapping[str, Path]] = None) -> Path:
    """A copy of SSP ``src`` that OMSimulator imports (see the module
    docstring): its master annotation with ``step`` in the top system,
    component annotations removed; ``fmus`` replaces archive members
    (``{"resources/X.fmu": path}``)."""
    with zipfile.ZipFile(src) as z:
        files = {n: z.read(n) for n in z.namelist()}
    text = files["SystemStructure.ssd"].decode()
    text = re.sub(r"\s*<ssd:Annotations>(?:(?!<ssd:Annotations>).)*?</ssd:Annotations>(?=\s*</ssd:Component>)",
                  "", text, flags=re.S)
    end = text.rindex("</ssd:System>")
    text = text[:end] + OMS_ANNOTATION.format(step=float(step)) + text[end:]
    files["SystemStructure.ssd"] = text.encode()
    for name, path in (fmus or {}).items():
        assert name in files, name
        files[name] = Path(path).read_bytes()
    with zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in files.items():
            z.writestr(name, data)
    return dst
