"""The Real values of a tfcosim FMU instance, shared with the FMU's C launcher.

The launcher (``tfcosim/build/data/fmu_launcher_fmi2.c``, the FMU's
``binaries/linux64/<id>.so`` in front of pythonfmu's runtime) can answer
``fmi2GetReal`` and ``fmi2SetReal`` without entering Python when the slave
shares its Real values with it. :func:`offer` makes the shared block and hands
it to the launcher while the launcher creates the instance; :class:`Shared`
is what the slave (``fmus/_base.py``) then keeps in step with its own values:

* ``values``: one double per value reference (the slots of non-Real variables
  are unused), ``flags``: per value reference ``GET`` (C may read it) and/or
  ``SET`` (C may write it), ``header.active``: 1 while C may answer.
* While ``active`` is 1 (Step Mode only) every ``GET`` slot holds the value
  Python would return, and C may write the ``SET`` slots (plain Real inputs):
  the slave reads them back (:meth:`Shared.pull`) before it uses its inputs.
* ``header.step`` (layout version 2): the address of a Python callable
  ``step(t, h)`` that the launcher's ``fmi2DoStep`` calls directly in Step
  Mode (:meth:`Shared.share_step`); it returns :data:`STEP_DONE`,
  :data:`STEP_DONE_LOGGED` or :data:`STEP_DECLINED` (nothing changed: the
  launcher then forwards the call to pythonfmu's ``doStep``).
* ``header.reset``: the address of a Python callable ``reset()`` that the
  launcher's ``fmi2Reset`` calls instead of pythonfmu's (which creates the
  slave anew): it puts the same slave back into its state right after
  instantiation and returns 1 (:meth:`Shared.share_reset`).

No launcher (pythonfmu's library alone), a launcher without
``tfcosim_share``, an instance not created by that launcher, or the
environment variable ``TFCOSIM_FMU_NO_SHARE=1``: :func:`offer` returns None
and every call goes through Python as before.

Bundled in each FMU as ``resources/tfcosim_fmu_share.py`` (``tfcosim.build``
``SHARE_MODULE``).
"""
from __future__ import annotations

import ctypes
import os
import struct
from typing import List, Optional, Sequence, Tuple

__all__ = ["ENV_NO_SHARE", "GET", "SET", "SHARE_VERSION", "SharedHeader", "Shared", "offer", "runs",
           "launcher_path", "STEP_DECLINED", "STEP_DONE", "STEP_DONE_LOGGED"]

#: set to 1 to keep every get/set in Python (for comparisons and tests)
ENV_NO_SHARE = "TFCOSIM_FMU_NO_SHARE"
#: layout version of :class:`SharedHeader` (``SHARE_VERSION`` in the C source)
SHARE_VERSION = 2
GET, SET = 1, 2
#: what the shared step function returns (``STEP_*`` in the C source)
STEP_DECLINED, STEP_DONE, STEP_DONE_LOGGED = 0, 1, 2


class SharedHeader(ctypes.Structure):
    """``struct tfcosim_shared`` of the launcher."""

    _fields_ = [("version", ctypes.c_uint32), ("n", ctypes.c_uint32), ("active", ctypes.c_int32),
                ("reserved", ctypes.c_int32), ("values", ctypes.POINTER(ctypes.c_double)),
                ("flags", ctypes.POINTER(ctypes.c_uint8)), ("step", ctypes.c_void_p), ("reset", ctypes.c_void_p)]


def runs(vrs: Sequence[int]) -> Tuple[Tuple[int, int], ...]:
    """Ascending value references as ``(start, stop)`` runs of consecutive ones."""
    out: List[List[int]] = []
    for vr in sorted(vrs):
        if out and out[-1][1] == vr:
            out[-1][1] = vr + 1
        else:
            out.append([vr, vr + 1])
    return tuple((a, b) for a, b in out)


class Shared:
    """The block shared with the launcher of one instance; it lives as long
    as the slave that made it (the launcher drops it when pythonfmu releases
    the slave: free, reset, an error)."""

    def __init__(self, flags: Sequence[int], real_slots: Sequence[int], input_slots: Sequence[int]):
        n = len(flags)
        self.values = (ctypes.c_double * n)()
        self.flags = (ctypes.c_uint8 * n)(*flags)
        self.header = SharedHeader(SHARE_VERSION, n, 0, 0, self.values, self.flags, None, None)
        self._step = self._reset = None
        #: runs of the Real slots (all copied on activation) and of the C-settable inputs
        self.real_runs = runs(real_slots)
        self.input_runs = runs(input_slots)
        self._real_packers = self.packers(self.real_runs)
        self._input_packers = self.packers(self.input_runs)

    def share_step(self, step) -> None:
        """Let the launcher call ``step(t, h)`` for fmi2DoStep in Step Mode
        (kept alive here: the launcher holds only its address)."""
        self._step = step
        self.header.step = id(step)

    @staticmethod
    def packers(slot_runs) -> Tuple:
        """``(struct, byte offset, start, stop)`` per run: one ``pack_into`` /
        ``unpack_from`` copies a run between ``v`` and the block (a ctypes slice
        makes a list and converts value by value: twice the time)."""
        return tuple((struct.Struct(f"={b - a}d"), a * 8, a, b) for a, b in slot_runs)

    def share_reset(self, reset) -> None:
        """Let the launcher call ``reset()`` for fmi2Reset (kept alive here)."""
        self._reset = reset
        self.header.reset = id(reset)

    def push_packed(self, v: list, packers) -> None:
        """Copy the runs of :meth:`packers` from ``v`` into the block."""
        values = self.values
        for S, off, a, b in packers:
            S.pack_into(values, off, *v[a:b])

    def push(self, v: list, slot_runs=None) -> None:
        """Copy the slots ``slot_runs`` (default: every Real one) of ``v`` into the block."""
        self.push_packed(v, self._real_packers if slot_runs is None else self.packers(slot_runs))

    def pull(self, v: list) -> None:
        """Copy the C-settable inputs from the block into ``v``."""
        values = self.values
        for S, off, a, b in self._input_packers:
            v[a:b] = S.unpack_from(values, off)


def launcher_path(resources: str, model_identifier: str) -> str:
    """The FMI 2 launcher of the FMU whose ``resources/`` folder is ``resources``."""
    return os.path.join(os.path.dirname(os.path.abspath(resources)), "binaries", "linux64",
                        model_identifier + ".so")


_dl = None


def _dl_functions():
    """``dlopen``/``dlsym``/``dlclose`` of the process (libc, or libdl before glibc 2.34)."""
    global _dl
    if _dl is None:
        try:
            lib = ctypes.CDLL(None)
            lib.dlopen
        except (OSError, AttributeError):
            lib = ctypes.CDLL("libdl.so.2")
        lib.dlopen.restype, lib.dlopen.argtypes = ctypes.c_void_p, [ctypes.c_char_p, ctypes.c_int]
        lib.dlsym.restype, lib.dlsym.argtypes = ctypes.c_void_p, [ctypes.c_void_p, ctypes.c_char_p]
        lib.dlclose.restype, lib.dlclose.argtypes = ctypes.c_int, [ctypes.c_void_p]
        _dl = lib
    return _dl


_SHARE_FN = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(SharedHeader))


def offer(resources: Optional[str], model_identifier: str, flags: Sequence[int],
          real_slots: Sequence[int], input_slots: Sequence[int]) -> Optional[Shared]:
    """A :class:`Shared` block bound to the launcher instance being created,
    or None (see the module docstring). Never raises: any failure means "not
    shared"."""
    if not resources or os.environ.get(ENV_NO_SHARE, "") == "1" or not any(flags):
        return None
    try:
        path = launcher_path(resources, model_identifier)
        if not os.path.isfile(path):
            return None
        dl = _dl_functions()
        # only a library this process has loaded already (the host's): never a new copy
        handle = dl.dlopen(os.fsencode(path), os.RTLD_NOLOAD | os.RTLD_LAZY)
        if not handle:
            return None
        try:
            fn = dl.dlsym(handle, b"tfcosim_share")
            if not fn:
                return None          # pythonfmu's library itself (built without a C compiler)
            shared = Shared(flags, real_slots, input_slots)
            return shared if _SHARE_FN(fn)(ctypes.byref(shared.header)) == 1 else None
        finally:
            dl.dlclose(handle)       # the host's own handle keeps the library loaded
    except (OSError, AttributeError, ValueError, TypeError):
        return None
