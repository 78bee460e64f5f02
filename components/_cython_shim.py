"""The few names of Cython's pure-Python mode that the modules of
:data:`components._compiled.COMPILED_MODULES` use, for an interpreter
without Cython.

With Cython installed those modules import the real ``cython`` module (whose
decorators and types do nothing either when the code is not compiled); this
stand-in only lets them run where Cython is missing. Compiled, they import
nothing: Cython resolves ``cython`` at compile time.
:mod:`components.extractor.normal_equations`, which is never compiled,
always uses this stand-in (importing Cython costs 15-25 ms).
"""
compiled = False          # running as Python source
int = int                 # noqa: A001 - cython.int: a C int when compiled
bint = bool               # cython.bint: a C truth value when compiled
Py_ssize_t = int          # cython.Py_ssize_t: a C index when compiled
void = None               # cython.void: a C function returning nothing


class double(float):
    """cython.double: a C double when compiled; ``double[::1]`` (a typed
    memoryview of doubles when compiled) is the same name here."""

    def __class_getitem__(cls, _item):
        return cls


def _same(obj):
    return obj


cclass = ccall = cfunc = _same    # decorators: extension type / C-callable function


def locals(**_types):     # noqa: A001 - cython.locals(name=type, ...): typed local variables
    return _same


def declare(_type, value=None):
    """cython.declare(type, value): a typed module variable when compiled."""
    return value
