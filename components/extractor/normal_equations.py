"""The solution of the seabed estimator's normal equations (E1): the four
coefficients of the local seabed fit from the weighted least squares'
symmetric 4 x 4 system, with small ridge terms for the coefficients the
points do not determine (:mod:`components.extractor.estimator`). Plain
Python in Cython's pure-Python mode, called twice per ping by
:mod:`components.extractor.fit`: the same IEEE double operations in the same
order wherever it runs."""
# Always the stand-in: this module runs as Python source (it is not one of
# components._compiled.COMPILED_MODULES), where Cython's own module would only
# give the same no-op decorators, and importing it costs a run 15-25 ms.
from .. import _cython_shim as cython

from .estimator import LINE_RIDGE, RIDGE_CROSS, RIDGE_CURVATURE, RIDGE_SLOPE, VIF_MAX

__all__ = ["solve_e1", "leverage", "collinear"]


@cython.locals(k=cython.double, f=cython.double, x0=cython.double, x1=cython.double, x2=cython.double,
               x3=cython.double, a10=cython.double, a11=cython.double, a12=cython.double, a13=cython.double,
               a20=cython.double, a21=cython.double, a22=cython.double, a23=cython.double, a30=cython.double,
               a31=cython.double, a32=cython.double, a33=cython.double)
@cython.ccall
def solve_e1(a00: cython.double, a01: cython.double, a02: cython.double, a03: cython.double,
             m11: cython.double, m12: cython.double, m13: cython.double, m22: cython.double,
             m23: cython.double, m33: cython.double, b0: cython.double, b1: cython.double,
             b2: cython.double, b3: cython.double
             ) -> tuple[cython.bint, cython.double, cython.double, cython.double, cython.double]:
    """Coefficients ``(ok, x0, x1, x2, x3)`` of (E1) in the fit's scaled
    coordinates from the normal equations ``M x = b`` of the weighted least
    squares (``M`` symmetric, given by its upper triangle ``a00 .. a03, m11
    .. m33``), with small ridge terms holding ``x2`` and ``x3`` at 0 (and
    ``x1`` a little) when the points do not determine them: Gaussian
    elimination, which needs no pivoting on a positive definite matrix,
    written out; ``ok`` false (and x zero) on a non-positive pivot."""
    k = a00 if a00 > 0.0 else 1.0
    a10, a11, a12, a13 = a01, m11 + RIDGE_SLOPE * k, m12, m13
    a20, a21, a22, a23 = a02, m12, m22 + RIDGE_CURVATURE * k, m23
    a30, a31, a32, a33 = a03, m13, m23, m33 + RIDGE_CROSS * k
    if a00 <= 0.0:
        return False, 0.0, 0.0, 0.0, 0.0
    f = a10 / a00; a11 -= f * a01; a12 -= f * a02; a13 -= f * a03; b1 -= f * b0  # noqa: E702
    f = a20 / a00; a21 -= f * a01; a22 -= f * a02; a23 -= f * a03; b2 -= f * b0  # noqa: E702
    f = a30 / a00; a31 -= f * a01; a32 -= f * a02; a33 -= f * a03; b3 -= f * b0  # noqa: E702
    if a11 <= 0.0:
        return False, 0.0, 0.0, 0.0, 0.0
    f = a21 / a11; a22 -= f * a12; a23 -= f * a13; b2 -= f * b1  # noqa: E702
    f = a31 / a11; a32 -= f * a12; a33 -= f * a13; b3 -= f * b1  # noqa: E702
    if a22 <= 0.0:
        return False, 0.0, 0.0, 0.0, 0.0
    f = a32 / a22; a33 -= f * a23; b3 -= f * b2  # noqa: E702
    if a33 <= 0.0:
        return False, 0.0, 0.0, 0.0, 0.0
    x3 = b3 / a33
    x2 = (b2 - a23 * x3) / a22
    x1 = (b1 - a12 * x2 - a13 * x3) / a11
    x0 = (b0 - a01 * x1 - a02 * x2 - a03 * x3) / a00
    return True, x0, x1, x2, x3


@cython.locals(ok=cython.bint, x0=cython.double, x1=cython.double, x2=cython.double, x3=cython.double)
@cython.ccall
def leverage(a00: cython.double, a01: cython.double, a02: cython.double, a03: cython.double,
             m11: cython.double, m12: cython.double, m13: cython.double, m22: cython.double,
             m23: cython.double, m33: cython.double, b0: cython.double, b1: cython.double,
             b2: cython.double, b3: cython.double) -> cython.double:
    """``q = B^T M^-1 B`` for the basis vector ``B = (b0, b1, b2, b3)`` of a
    position and the normal matrix ``M`` of :func:`solve_e1` (with its ridge
    terms): the fit's depth variance there is ``sigma^2 q`` for points of
    depth noise ``sigma`` and weight 1 (a weight is a precision relative to
    that). Infinite when ``M`` is not positive definite."""
    ok, x0, x1, x2, x3 = solve_e1(a00, a01, a02, a03, m11, m12, m13, m22, m23, m33, b0, b1, b2, b3)
    if not ok:
        return float("inf")
    return b0 * x0 + b1 * x1 + b2 * x2 + b3 * x3


@cython.locals(q=cython.double, q_line=cython.double)
@cython.ccall
def collinear(a00: cython.double, a01: cython.double, a02: cython.double, a03: cython.double,
              m11: cython.double, m12: cython.double, m13: cython.double, m22: cython.double,
              m23: cython.double, m33: cython.double) -> cython.bint:
    """True when fitting the curvature inflates the variance of the slope at
    the vehicle, ``e1^T M^-1 e1``, by more than ``VIF_MAX`` over a line's
    (``M`` with ``LINE_RIDGE`` on ``m22``): the points lie too close together
    or too far to one side for the slope and the curvature to be told apart."""
    if a00 <= 0.0:
        return False
    q = leverage(a00, a01, a02, a03, m11, m12, m13, m22, m23, m33, 0.0, 1.0, 0.0, 0.0)
    q_line = leverage(a00, a01, a02, a03, m11, m12, m13, m22 + LINE_RIDGE * a00, m23, m33, 0.0, 1.0, 0.0, 0.0)
    return q > VIF_MAX * q_line
