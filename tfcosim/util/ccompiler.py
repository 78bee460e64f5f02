"""The system C compiler, as ``tfcosim build`` finds it: ``$CC`` (split like
a shell word list, so ``CC="ccache gcc"`` works), else ``cc`` on ``PATH``."""
from __future__ import annotations

import os
import shlex
import shutil
from typing import List, Optional

__all__ = ["compiler", "compiler_name"]


def compiler_name() -> str:
    """What is looked for: ``$CC`` or ``cc``."""
    return os.environ.get("CC") or "cc"


def compiler() -> Optional[List[str]]:
    """The compiler's argv prefix, or None when it is not installed."""
    argv = shlex.split(compiler_name())
    return argv if argv and shutil.which(argv[0]) else None
