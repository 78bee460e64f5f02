"""The sum of the paper's Gaussian seabed features, eq (23), at one point:
what the sounders' ray cast evaluates a dozen times per beam and ping.

``depth = base - Σ h_n exp(((x - x_n)² + (y - y_n)²) k_n)`` with
``k_n = -1/(2 σ_n²)``, and its gradient ``Σ h_n exp(...) q_n (x - x_n, y - y_n)``
with ``q_n = 1/σ_n²``; ``terms`` is the tuple of ``(x_n, y_n, h_n, k_n, q_n)``
that :class:`components.seabed.analytic.GaussianSeabed` prepares. Written in
Cython's pure-Python mode (:mod:`components._compiled`): plain Python, or
compiled by ``tfcosim build`` with the same operations in the same order,
to the same last bit.
"""
try:
    import cython
except ImportError:               # no Cython here: the same code as plain Python
    from .. import _cython_shim as cython

if cython.compiled:
    from cython.cimports.libc.math import exp
else:
    from math import exp

COMPILED = cython.compiled
"""True when this is the compiled copy."""


@cython.ccall
def depth(terms: tuple, base: cython.double, x: cython.double, y: cython.double) -> cython.double:
    """Eq (23): the depth at ``(x, y)`` (m, positive down); the first value of
    :func:`depth_and_gradient`, computed by the same operations."""
    return depth_and_gradient(terms, base, x, y)[0]


@cython.ccall
def depth_and_gradient(terms: tuple, base: cython.double, x: cython.double, y: cython.double
                       ) -> tuple[cython.double, cython.double, cython.double]:
    """Eq (23) and its gradient at ``(x, y)``: ``(depth, ∂depth/∂x, ∂depth/∂y)``."""
    d: cython.double = base
    gx: cython.double = 0.0
    gy: cython.double = 0.0
    xn: cython.double
    yn: cython.double
    h: cython.double
    k: cython.double
    q: cython.double
    dx: cython.double
    dy: cython.double
    t: cython.double
    for xn, yn, h, k, q in terms:
        dx = x - xn
        dy = y - yn
        t = h * exp((dx * dx + dy * dy) * k)
        d -= t
        t *= q
        gx += t * dx
        gy += t * dy
    return d, gx, gy
