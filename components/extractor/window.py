# cython: boundscheck=False, wraparound=False, initializedcheck=False
"""The seabed fit's adaptive window at the vehicle (E1w, ``fit_window = 1``).

A quadratic (E1) over the fixed window ``-fit_behind .. fit_ahead`` (40 m)
cannot follow a seabed whose wavelength is comparable (sinusoids of 30-60 m,
trenches, ridges, roughness): its depth and slope under the vehicle lag
the seabed. A smaller window follows it, but with range noise its depth and
slope scatter more. Which window to trust is decided per ping by the
intersection of confidence intervals (ICI; Goldenshluger & Nemirovski 1997,
Katkovnik 1999, local polynomial regression): the nested windows
``h_k (-fit_behind .. fit_ahead)``, ``h = SCALES`` (smallest first), give the
coefficients ``a(k)`` of (E1) from the same weighted points (E2); the depth
``a0(k)`` and slope ``a1(k)`` at the vehicle have the standard deviations
``sigma sqrt(e^T M_k^-1 e)`` (``M_k`` the window's normal matrix with its
ridge terms, ``e`` the unit vector of the coefficient); the chosen window is
the largest ``k`` for which the intervals

    a0(j) +- GAMMA sd(a0(j)),  a1(j) +- GAMMA sd(a1(j)),   j = 1 .. k      (E1w)

still have a common point. While a larger window only averages more noise,
its interval lies inside the smaller ones'; once its bias (the seabed curving
away from the quadratic) exceeds about GAMMA standard deviations of the
smaller window, the intervals part and the smaller window is used.

``sigma`` is the range noise of a vertical beam, estimated on every ping from
the weighted residuals of the smallest supported window (the one least
biased by the seabed's shape; floored at SIGMA_FLOOR): ``sigma^2 = sum w r^2
/ (sum w / g (1 - 4 / n))``, ``g`` the points' geometry weights (E2), so that
the estimate does not depend on how the weights are scaled. Under 0.5 m range
noise the intervals are wide and the full window stays; on a smooth,
noiselessly measured seabed they are narrow and the window shrinks where the
seabed curves. A window with fewer than WINDOW_MIN_POINTS points, or whose
points span less than WINDOW_MIN_SPAN of its length, takes no part. Until
the noise estimate has been pooled over SIGMA_PINGS pings (the first seconds
of a mission, or after a reset) the full window is kept: one window's 8
degrees of freedom scatter sigma by 25 %, and an underestimated sigma makes
the intervals too narrow, so that a small window's noise would pass for the
seabed's shape.

Each window's fit has the fixed window's order (D24): a line while it holds
fewer than MIN_POINTS_CURVED points whose design cannot tell the curvature
from the slope, decided on the fit's first pass and kept through its Huber
reweighting; the full window's normal matrix carries that line hold into the
gate (E3) as the fixed window's does.

The fit's record (:class:`components.extractor.estimator.SeabedFit`: the
outlier gate, the envelopes, the plausibility check) stays the full window's:
the window chosen here is the best one *at the vehicle*, not ahead of it. The
command (depth, slope, curvature under the vehicle) takes the chosen window's
:attr:`a0`, :attr:`a1`, :attr:`a2`.

All sums of all windows are made in one pass over the points, into a table
allocated once (Cython pure-Python mode, :mod:`components._compiled`)."""
import math
from array import array

try:
    import cython
except ImportError:               # no Cython here: the same code as plain Python
    from .. import _cython_shim as cython

if cython.compiled:
    from cython.cimports.libc.math import sqrt
else:
    from math import sqrt

from .normal_equations import collinear, leverage, solve_e1
from .estimator import CAPACITY, INV_S_SCALE, LINE_RIDGE, MIN_POINTS_CURVED

__all__ = ["AdaptiveWindow", "SCALES", "GAMMA", "SIGMA_FLOOR", "WINDOW_MIN_POINTS", "WINDOW_MIN_SPAN",
           "SIGMA_MIN_POINTS", "SIGMA_PINGS", "COMPILED"]

COMPILED = cython.compiled
"""True when this is the compiled copy."""

#: Window lengths relative to the full window (smallest first; the last is the full window).
SCALES = (0.4, 0.6, 1.0)
#: Half-width of the confidence intervals in standard deviations: two
#: independent estimates without bias part with probability below 5 %, and
#: nested windows share points (their difference is smaller still).
GAMMA = 2.0
#: Floor (m) of the estimated range noise: the placement error of a hit point
#: (pose interpolation, pitch and heading at the ping) on a noiseless sounder.
SIGMA_FLOOR = 0.05
#: Support of a window: at least twice the four coefficients of (E1) ...
WINDOW_MIN_POINTS = 8
#: ... spanning at least this fraction of the window's length.
WINDOW_MIN_SPAN = 0.25
#: Points of the window whose residuals give the noise: 8 degrees of freedom
#: (the estimate's relative standard deviation 1 / sqrt(2 * 8) = 25 %).
SIGMA_MIN_POINTS = 12
#: Pings over which the noise estimate is pooled (5 s at 2 Hz): the noise of
#: the sounders changes slowly, a window's residuals from ping to ping.
SIGMA_PINGS = 10.0

_CAP = cython.declare(cython.Py_ssize_t, CAPACITY)
_INV_S = cython.declare(cython.double, INV_S_SCALE)
_INF = cython.declare(cython.double, math.inf)
_MIN_POINTS = cython.declare(cython.double, WINDOW_MIN_POINTS)
_SIGMA_POINTS = cython.declare(cython.double, SIGMA_MIN_POINTS)
_MIN_CURVED = cython.declare(cython.double, MIN_POINTS_CURVED)
_LINE = cython.declare(cython.double, LINE_RIDGE)
# the layout of components.extractor.fit's tables: rows of its work table P (one
# ping's slice, column i = point j0 + i) and of its point table A
_S = cython.declare(cython.Py_ssize_t, 0)               # along track (m)
_C = cython.declare(cython.Py_ssize_t, 2 * CAPACITY)    # across track (m)
_W = cython.declare(cython.Py_ssize_t, 4 * CAPACITY)    # (E2) weight of a fit point; -1 for others
_Z = cython.declare(cython.Py_ssize_t, 4 * CAPACITY)    # A: seabed depth (m)
_G = cython.declare(cython.Py_ssize_t, 12 * CAPACITY)   # A: geometry weight g of the point (E2)
# one window's sums: M (upper triangle, 10), r (4), sum w z^2, points, sum w / g, s min, s max
_ROW = cython.declare(cython.Py_ssize_t, 19)


@cython.cclass
class AdaptiveWindow:
    """Chooses the fit's window at the vehicle by (E1w); ``params``: the
    extractor's parameters (``fit_behind``, ``fit_ahead``). Called by
    :class:`components.extractor.fit.SeabedEstimator` in place of its fixed
    window's fit."""

    _T: object              # sums of the nested windows, array('d') of _ROW x len(SCALES)
    _lo: object             # the windows' bounds along track (m)
    _hi: object
    _h: object              # their scales
    _line: object           # per window 1.0 where its fit is a line (D24's order, decided on the first pass)
    _nk: cython.Py_ssize_t
    _gamma: cython.double
    _a0: cython.double      # the chosen window's coefficients (m, 1, 1/m) and its scale
    _a1: cython.double
    _a2: cython.double
    _scale: cython.double
    _sigma: cython.double
    _s2: cython.double      # the pooled sigma^2 (-1: none yet) and its value at the start of this ping
    _s2_prev: cython.double
    _pooled: cython.double  # pings whose noise estimate the pooled one holds
    _zref: cython.double    # the depth the last fit's sums are relative to (m)

    def __init__(self, params, scales=SCALES, gamma=GAMMA):
        self._nk = len(scales)
        self._lo = array("d", [-params.fit_behind * h for h in scales])
        self._hi = array("d", [params.fit_ahead * h for h in scales])
        self._h = array("d", scales)
        self._line = array("d", bytes(8 * self._nk))
        self._T = array("d", bytes(8 * _ROW * self._nk))
        self._gamma = gamma
        self._a0 = self._a1 = self._a2 = self._scale = self._sigma = self._zref = 0.0
        self.reset()

    @property
    def a0(self) -> float:
        """Seabed depth under the vehicle (m) of the chosen window."""
        return self._a0

    @property
    def a1(self) -> float:
        """Depth slope along track (1) of the chosen window."""
        return self._a1

    @property
    def a2(self) -> float:
        """Half the along-track curvature (1/m) of the chosen window."""
        return self._a2

    @property
    def scale(self) -> float:
        """Length of the chosen window relative to the full one."""
        return self._scale

    @property
    def sigma(self) -> float:
        """The range noise (m) the last choice assumed."""
        return self._sigma

    @cython.locals(i=cython.Py_ssize_t, k=cython.Py_ssize_t, o=cython.Py_ssize_t, r=cython.Py_ssize_t,
                   w=cython.double, s=cython.double, b1=cython.double, b2=cython.double, c=cython.double,
                   z=cython.double, wb=cython.double, zref=cython.double, first=cython.bint, ok=cython.bint,
                   b0=cython.double, b3=cython.double)
    def fit(self, A: cython.double[::1], P: cython.double[::1], M: cython.double[::1],
            j0: cython.Py_ssize_t, m: cython.Py_ssize_t, decide: cython.bint = True):
        """(E1) over the fit points of ``P`` (``w >= 0``, the slice ``j0 ..
        j0 + m`` of ``A``) in every window; the full window's normal matrix
        (with its ridge terms' line hold, as the fixed window's) goes to
        ``M[10:20]`` and its ``(ok, b0, b1, b2, b3)`` (scaled coordinates, as
        :func:`solve_e1`) is returned; the window at the vehicle is chosen by
        (E1w). Each window's fit is a line where D24's rule says so for its
        own points (fewer than MIN_POINTS_CURVED that cannot tell the
        curvature from the slope), decided on a ``decide`` pass and kept
        through the Huber reweighting's."""
        T: cython.double[::1] = self._T
        L: cython.double[::1] = self._lo
        H: cython.double[::1] = self._hi
        nk: cython.Py_ssize_t = self._nk
        for k in range(nk):
            o = k * _ROW
            for r in range(17):
                T[o + r] = 0.0
            T[o + 17] = _INF
            T[o + 18] = -_INF
        zref = 0.0
        first = True
        for i in range(m):
            w = P[_W + i]
            if w < 0.0:
                continue
            s = P[_S + i]
            k = 0                          # the smallest window that holds the point
            while k < nk - 1 and (s < L[k] or s > H[k]):
                k += 1
            o = k * _ROW
            if first:                      # depths relative to the first point: no cancellation in sum w z^2
                zref = A[_Z + j0 + i]
                first = False
            z = A[_Z + j0 + i] - zref
            b1 = s * _INV_S
            b2 = b1 * b1
            c = P[_C + i]
            T[o] += w
            T[o + 1] += w * b1
            T[o + 2] += w * b2
            T[o + 3] += w * c
            T[o + 10] += w * z
            wb = b1 * w
            T[o + 4] += wb * b1
            T[o + 5] += wb * b2
            T[o + 6] += wb * c
            T[o + 11] += wb * z
            wb = b2 * w
            T[o + 7] += wb * b2
            T[o + 8] += wb * c
            T[o + 12] += wb * z
            wb = c * w
            T[o + 9] += wb * c
            T[o + 13] += wb * z
            T[o + 14] += w * z * z
            T[o + 15] += 1.0
            T[o + 16] += w / A[_G + j0 + i]
            T[o + 17] = s if s < T[o + 17] else T[o + 17]
            T[o + 18] = s if s > T[o + 18] else T[o + 18]
        for k in range(1, nk):             # a window's sums include the smaller windows'
            o = k * _ROW
            for r in range(17):
                T[o + r] += T[o - _ROW + r]
            T[o + 17] = T[o - _ROW + 17] if T[o - _ROW + 17] < T[o + 17] else T[o + 17]
            T[o + 18] = T[o - _ROW + 18] if T[o - _ROW + 18] > T[o + 18] else T[o + 18]
        self._zref = zref
        if decide:
            self._order(T)
        o = (nk - 1) * _ROW
        for r in range(10):
            M[10 + r] = T[o + r]
        M[17] += _LINE * T[o] if self._line[nk - 1] != 0.0 else 0.0
        ok, b0, b1, b2, b3 = _solve(T, o, 1.0, self._line[nk - 1])
        if not ok:
            return False, 0.0, 0.0, 0.0, 0.0
        self._choose(T, zref, b0, b1, b2)
        return True, b0 + zref, b1, b2, b3

    @cython.locals(k=cython.Py_ssize_t, o=cython.Py_ssize_t, sig2=cython.double, d0=cython.double,
                   d1=cython.double, lo0=cython.double, hi0=cython.double, lo1=cython.double,
                   hi1=cython.double, n=cython.double, h=cython.double, ok=cython.bint, c0=cython.double, c1=cython.double,
                   c2=cython.double, c3=cython.double, ln=cython.double)
    @cython.cfunc
    def _choose(self, T: cython.double[::1], zref: cython.double, f0: cython.double, f1: cython.double,
                f2: cython.double) -> cython.void:
        """(E1w) over the windows' sums ``T``; ``f0 .. f2`` the full window's
        coefficients (scaled, depth relative to ``zref``), kept when no
        smaller window is supported."""
        L: cython.double[::1] = self._lo
        H: cython.double[::1] = self._hi
        V: cython.double[::1] = self._h
        Q: cython.double[::1] = self._line
        g: cython.double = self._gamma
        nk: cython.Py_ssize_t = self._nk
        sig2 = self._noise(T)
        lo0 = lo1 = -_INF
        hi0 = hi1 = _INF
        self._a0, self._a1, self._a2, self._scale = f0 + zref, f1 * _INV_S, f2 * (_INV_S * _INV_S), 1.0
        if self._pooled < SIGMA_PINGS:     # sigma not yet pooled over its pings: intervals not to be trusted
            return
        for k in range(nk):
            o = k * _ROW
            n = T[o + 15]
            if n < _MIN_POINTS or T[o + 18] - T[o + 17] < WINDOW_MIN_SPAN * (H[k] - L[k]):
                continue
            h = V[k]
            ln = Q[k]
            ok, c0, c1, c2, c3 = _solve(T, o, h, ln)
            if not ok:
                continue
            d0 = g * sqrt(sig2 * _lev(T, o, h, ln, 1.0, 0.0))
            d1 = g * sqrt(sig2 * _lev(T, o, h, ln, 0.0, 1.0)) / h      # of c1, the slope per S_SCALE
            lo0 = c0 - d0 if c0 - d0 > lo0 else lo0
            hi0 = c0 + d0 if c0 + d0 < hi0 else hi0
            lo1 = c1 - d1 if c1 - d1 > lo1 else lo1
            hi1 = c1 + d1 if c1 + d1 < hi1 else hi1
            if lo0 > hi0 or lo1 > hi1:     # this window's bias shows: the last one stands
                break
            self._a0, self._a1, self._a2 = c0 + zref, c1 * _INV_S, c2 * (_INV_S * _INV_S)
            self._scale = h

    @cython.locals(k=cython.Py_ssize_t, q=cython.Py_ssize_t, n=cython.double, s2=cython.double,
                   ok=cython.bint, c0=cython.double, c1=cython.double, c2=cython.double, c3=cython.double)
    @cython.cfunc
    def _noise(self, T: cython.double[::1]) -> cython.double:
        """``sigma^2`` (E1w): this ping's estimate from the residuals of the
        smallest window but the full one with SIGMA_MIN_POINTS points, pooled
        over the pings (an exponential average over SIGMA_PINGS); the full
        window's residuals (biased by the seabed's shape) only until a smaller
        window has given one; at least SIGMA_FLOOR^2."""
        V: cython.double[::1] = self._h
        Q: cython.double[::1] = self._line
        nk: cython.Py_ssize_t = self._nk
        s2 = -1.0
        for k in range(nk):
            q = k * _ROW
            n = T[q + 15]
            if n >= _SIGMA_POINTS and (k < nk - 1 or self._s2_prev < 0.0):
                ok, c0, c1, c2, c3 = _solve(T, q, V[k], Q[k])
                if ok:
                    s2 = _rss(T, q, c0, c1, c2, c3) / (T[q + 16] * (1.0 - 4.0 / n))
                    break
        if s2 < 0.0:
            s2 = self._s2_prev
        elif self._s2_prev >= 0.0 and k < nk - 1:
            s2 = self._s2_prev + (s2 - self._s2_prev) * (1.0 / SIGMA_PINGS)
        self._s2 = s2
        s2 = s2 if s2 > SIGMA_FLOOR * SIGMA_FLOOR else SIGMA_FLOOR * SIGMA_FLOOR
        self._sigma = sqrt(s2)
        return s2

    @cython.locals(o=cython.Py_ssize_t, ok=cython.bint, c0=cython.double, c1=cython.double, c2=cython.double,
                   c3=cython.double)
    def window_fit(self, k: cython.Py_ssize_t):
        """``(ok, a0, a1, a2, line, points)`` of window ``k`` (0 the smallest) in
        the last :meth:`fit`: its depth (m), slope (1) and half curvature (1/m)
        at the vehicle, whether D24 held it a line, and its points; for
        inspection, not used by the command."""
        if k < 0 or k >= self._nk:
            raise IndexError(k)
        T: cython.double[::1] = self._T
        Q: cython.double[::1] = self._line
        o = k * _ROW
        ok, c0, c1, c2, c3 = _solve(T, o, self._h[k], Q[k])
        return ok, c0 + self._zref, c1 * _INV_S, c2 * (_INV_S * _INV_S), Q[k] != 0.0, int(T[o + 15])

    @cython.locals(k=cython.Py_ssize_t, o=cython.Py_ssize_t, h=cython.double, u=cython.double,
                   u2=cython.double)
    @cython.cfunc
    def _order(self, T: cython.double[::1]) -> cython.void:
        """D24 in each window: its fit is a line while it has fewer than
        MIN_POINTS_CURVED points whose design cannot tell the curvature from
        the slope (:func:`collinear`, in the window's scaled coordinates)."""
        Q: cython.double[::1] = self._line
        V: cython.double[::1] = self._h
        for k in range(self._nk):
            o = k * _ROW
            Q[k] = 0.0
            if T[o + 15] < _MIN_CURVED:
                u = 1.0 / V[k]
                u2 = u * u
                if collinear(T[o], T[o + 1] * u, T[o + 2] * u2, T[o + 3], T[o + 4] * u2, T[o + 5] * (u2 * u),
                             T[o + 6] * u, T[o + 7] * (u2 * u2), T[o + 8] * u2, T[o + 9]):
                    Q[k] = 1.0

    def new_ping(self) -> None:
        """A new ping: the noise estimate of the last one is the pooled one's
        start (the fit may be made twice per ping, before and after its Huber
        reweighting; the last one counts)."""
        self._s2_prev = self._s2
        self._pooled += 1.0 if self._s2 >= 0.0 else 0.0

    def reset(self) -> None:
        """Forget the noise estimate."""
        self._s2 = self._s2_prev = -1.0
        self._pooled = 0.0


@cython.locals(u=cython.double, u2=cython.double, ok=cython.bint, c0=cython.double, c1=cython.double,
               c2=cython.double, c3=cython.double)
@cython.cfunc
def _solve(T: cython.double[::1], o: cython.Py_ssize_t, h: cython.double, line: cython.double
           ) -> tuple[cython.bint, cython.double, cython.double, cython.double, cython.double]:
    """(E1) of the window of scale ``h`` whose sums start at ``T[o]``, solved
    in along-track coordinates scaled by ``h`` (``s / (h S_SCALE)``), so that
    the ridge terms of :func:`solve_e1` hold the slope and curvature of every
    window alike relative to its length; coefficients returned in the fit's
    scaled coordinates (``s / S_SCALE``). ``h = 1``: exactly :func:`solve_e1`.
    ``line`` nonzero: the curvature held at 0 (D24, LINE_RIDGE)."""
    u = 1.0 / h
    u2 = u * u
    ok, c0, c1, c2, c3 = solve_e1(T[o], T[o + 1] * u, T[o + 2] * u2, T[o + 3], T[o + 4] * u2,
                                  T[o + 5] * (u2 * u), T[o + 6] * u,
                                  T[o + 7] * (u2 * u2) + (_LINE * T[o] if line != 0.0 else 0.0), T[o + 8] * u2,
                                  T[o + 9], T[o + 10], T[o + 11] * u, T[o + 12] * u2, T[o + 13])
    return ok, c0, c1 * u, c2 * u2, c3


@cython.locals(u=cython.double, u2=cython.double)
@cython.cfunc
def _lev(T: cython.double[::1], o: cython.Py_ssize_t, h: cython.double, line: cython.double,
         e0: cython.double, e1: cython.double) -> cython.double:
    """``e^T M^-1 e`` of the window of scale ``h`` at ``T[o]`` (its scaled
    coordinates and line hold, as :func:`_solve`) for ``e = (e0, e1, 0,
    0)``: the variance factor of the depth (``e0 = 1``) or of the slope per
    ``h S_SCALE`` metres (``e1 = 1``) at the vehicle."""
    u = 1.0 / h
    u2 = u * u
    return leverage(T[o], T[o + 1] * u, T[o + 2] * u2, T[o + 3], T[o + 4] * u2, T[o + 5] * (u2 * u),
                    T[o + 6] * u, T[o + 7] * (u2 * u2) + (_LINE * T[o] if line != 0.0 else 0.0), T[o + 8] * u2,
                    T[o + 9], e0, e1, 0.0, 0.0)


@cython.locals(q=cython.double)
@cython.cfunc
def _rss(T: cython.double[::1], o: cython.Py_ssize_t, b0: cython.double, b1: cython.double,
         b2: cython.double, b3: cython.double) -> cython.double:
    """Weighted residual sum of squares ``sum w (z - B^T b)^2 = sum w z^2 -
    2 b^T r + b^T M b`` of the window at ``T[o]`` for coefficients ``b``
    (exact for any b, the ridge-held one too); not below 0."""
    q = T[o + 14] - 2.0 * (b0 * T[o + 10] + b1 * T[o + 11] + b2 * T[o + 12] + b3 * T[o + 13])
    q += b0 * (b0 * T[o] + 2.0 * (b1 * T[o + 1] + b2 * T[o + 2] + b3 * T[o + 3]))
    q += b1 * (b1 * T[o + 4] + 2.0 * (b2 * T[o + 5] + b3 * T[o + 6]))
    q += b2 * (b2 * T[o + 7] + 2.0 * b3 * T[o + 8]) + b3 * b3 * T[o + 9]
    return q if q > 0.0 else 0.0
