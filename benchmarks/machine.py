"""What the numbers were measured on: CPU, cores, load, interpreter and the
versions of every package a row depends on (stored in the JSON so results
from different days and machines can be told apart)."""
from __future__ import annotations

import os
import platform
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path
from typing import Dict, Optional

__all__ = ["machine_info", "package_versions", "PACKAGES"]

#: distribution names whose versions go into the JSON
PACKAGES = ("numpy", "fmpy", "pythonfmu", "libcosimpy", "ecospy", "cofmupy", "scipy", "pandas")


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _version(dist: str) -> Optional[str]:
    from importlib import metadata
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def package_versions() -> Dict[str, Optional[str]]:
    return {p: _version(p) for p in PACKAGES}


def _git_commit(root: Path) -> Optional[str]:
    """The checked-out commit (read-only ``git rev-parse``), if any."""
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True,
                             text=True, timeout=5)
        return out.stdout.strip() if out.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def machine_info() -> Dict:
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        usable = os.cpu_count()
    try:
        load = list(os.getloadavg())
    except OSError:  # pragma: no cover
        load = None
    return {
        "cpu_model": _cpu_model(),
        "cores": os.cpu_count(),
        "cores_usable": usable,
        "load_average_1_5_15": load,
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "python_implementation": platform.python_implementation(),
        "executable": sys.executable,
        "packages": package_versions(),
        "commit": _git_commit(Path(__file__).resolve().parent.parent),
        "date_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }
