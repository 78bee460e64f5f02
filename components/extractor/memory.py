# cython: boundscheck=False, wraparound=False, initializedcheck=False
"""The paper method's memory of hit points (``components.extractor``,
``method = 0`` with the outlier gate or the preview on): a ring buffer of
hit points ``(S_j, z_j)`` in along-track coordinates (``S`` dead-reckoned by
the extractor), the seabed line near a position (the outlier gate's
prediction, :mod:`components.extractor.gate`) and the preview's safety
envelope over the points ahead. The rules are stated in the extractor's
module docstring and in ``docs/reliability.md``.

Written in Cython's pure-Python mode (:mod:`components._compiled`): it runs
as ordinary Python, and when ``tfcosim build`` could compile it the compiled
copy runs the same loops in C doubles, to the same last bit. A query scans
the (at most :data:`CAPACITY`) slots once; buffers are allocated once. The
annotations and ``cython.locals`` only matter to the compiler.
"""
import math
from array import array

try:
    import cython
except ImportError:               # no Cython here: the same code as plain Python
    from .. import _cython_shim as cython

from .robust import MIN_LINE_POINTS

__all__ = ["TrackMemory", "theil_sen_line", "CAPACITY", "FIT_POINTS", "PAIR_MIN_DX", "COMPILED"]

COMPILED = cython.compiled
"""True when this is the compiled copy."""

#: Hit points kept (3 per ping: 64 pings, 32 s at 2 Hz).
CAPACITY = 192
#: Points (nearest along track) the gate's line is fitted to.
FIT_POINTS = 15
#: Pairs of points closer than this along track (m) give no slope to the line.
PAIR_MIN_DX = 0.2

_CAP = cython.declare(cython.Py_ssize_t, CAPACITY)
_FIT = cython.declare(cython.Py_ssize_t, FIT_POINTS)
_MIN = cython.declare(cython.Py_ssize_t, MIN_LINE_POINTS)
_MIN_DX = cython.declare(cython.double, PAIR_MIN_DX)
_INF = cython.declare(cython.double, math.inf)
_WORK = cython.declare(cython.Py_ssize_t, FIT_POINTS * (FIT_POINTS - 1) // 2)   # pairs of FIT_POINTS


@cython.locals(lo=cython.Py_ssize_t, hi=cython.Py_ssize_t, i=cython.Py_ssize_t, j=cython.Py_ssize_t,
               h=cython.Py_ssize_t, x=cython.double, t=cython.double)
@cython.cfunc
def _median(v: cython.double[::1], n: cython.Py_ssize_t) -> cython.double:
    """Median of ``v[0:n]`` (n >= 1; the mean of the two middle values for an
    even n): the value a sort would put in the middle, found by Wirth's
    selection (``v[0:n]`` is reordered)."""
    h = n // 2
    lo = 0
    hi = n - 1
    while lo < hi:                  # v[h] is the h-th smallest, v[:h] <= v[h] <= v[h + 1:]
        x = v[h]
        i = lo
        j = hi
        while i <= j:
            while v[i] < x:
                i += 1
            while x < v[j]:
                j -= 1
            if i <= j:
                t = v[i]
                v[i] = v[j]
                v[j] = t
                i += 1
                j -= 1
        if j < h:
            lo = i
        if h < i:
            hi = j
    if n % 2:
        return v[h]
    x = v[0]                        # the (h - 1)-th smallest: the largest of v[:h]
    for i in range(1, h):
        x = v[i] if v[i] > x else x
    return 0.5 * (x + v[h])


@cython.locals(i=cython.Py_ssize_t, j=cython.Py_ssize_t, m=cython.Py_ssize_t, dx=cython.double,
               b=cython.double)
@cython.cfunc
def _theil_sen(x: cython.double[::1], z: cython.double[::1], n: cython.Py_ssize_t,
               slope_max: cython.double, work: cython.double[::1]
               ) -> tuple[cython.bint, cython.double, cython.double]:
    """:func:`theil_sen_line` of the points ``(x[k], z[k])``, ``k < n``:
    ``(ok, z0, b)``; ``work`` holds at least ``max(n (n - 1) / 2, n)`` values."""
    if n < _MIN:
        return False, 0.0, 0.0
    m = 0
    for i in range(n):
        for j in range(i + 1, n):
            dx = x[j] - x[i]
            if abs(dx) > _MIN_DX:
                work[m] = (z[j] - z[i]) / dx
                m += 1
    b = _median(work, m) if m else 0.0
    b = slope_max if b > slope_max else (-slope_max if b < -slope_max else b)
    for i in range(n):
        work[i] = z[i] - b * x[i]
    return True, _median(work, n), b


def theil_sen_line(x, z, slope_max):
    """Theil-Sen line ``z = z0 + b x`` through the points ``(x[k], z[k])``
    (sequences of floats): ``b`` the median of the pairwise slopes (pairs
    more than :data:`PAIR_MIN_DX` apart; clipped to ``+-slope_max``; 0
    without such pairs), ``z0`` the median of ``z - b x``. About a quarter of
    the points can be outliers without tilting it. ``None`` with fewer than
    :data:`~components.extractor.robust.MIN_LINE_POINTS` points. The result does not
    depend on the order of the points: a pair's slope is the same either way
    round, and medians sort. Returns ``(z0, b)``."""
    n = len(x)
    work = array("d", bytes(8 * max(n * (n - 1) // 2, n, 1)))
    ok, z0, b = _theil_sen(array("d", x), array("d", z), n, slope_max, work)
    return (z0, b) if ok else None


@cython.cclass
class TrackMemory:
    """Ring buffer of accepted hit points in along-track coordinates: slot
    ``j < n`` holds the along-track position ``S_j`` (m; ``inf`` once
    forgotten: never selected again until the slot is reused) and the seabed
    depth ``z_j`` (m)."""

    _S: object               # array('d') of CAPACITY slots: along-track position (m)
    _Z: object               # array('d'): seabed depth (m)
    _D: object               # work: |x| (m), x (m), z (m) of the line's points, nearest first
    _X: object
    _Zc: object
    _W: object               # work: pairwise slopes, residuals
    _n: cython.Py_ssize_t
    _i: cython.Py_ssize_t

    def __init__(self):
        self._S = array("d", bytes(8 * CAPACITY))
        self._Z = array("d", bytes(8 * CAPACITY))
        self._D = array("d", bytes(8 * FIT_POINTS))
        self._X = array("d", bytes(8 * FIT_POINTS))
        self._Zc = array("d", bytes(8 * FIT_POINTS))
        self._W = array("d", bytes(8 * _WORK))
        self.reset()

    def reset(self) -> None:
        """Forget every point."""
        self._n = 0
        self._i = 0

    @property
    def n(self) -> int:
        """Slots in use."""
        return self._n

    def slots(self):
        """``(S, z)``: the slots in use, as lists (slot order)."""
        return list(self._S[:self._n]), list(self._Z[:self._n])

    def store(self, s_abs: cython.double, z: cython.double) -> None:
        """Store a hit point in the next slot (the oldest once the ring is full)."""
        S: cython.double[::1] = self._S
        Z: cython.double[::1] = self._Z
        S[self._i] = s_abs
        Z[self._i] = z
        self._i = (self._i + 1) % _CAP
        if self._n < _CAP:
            self._n += 1

    @cython.locals(j=cython.Py_ssize_t, k=cython.Py_ssize_t, i=cython.Py_ssize_t, ic=cython.Py_ssize_t,
                   d=cython.double, x=cython.double, best=cython.double, centre=cython.double,
                   ok=cython.bint, z0=cython.double, b=cython.double, lo=cython.double, hi=cython.double)
    def line(self, s_abs: cython.double, window: cython.double, slope_max: cython.double):
        """Seabed line near along-track position ``s_abs`` (m): a Theil-Sen
        line (:func:`theil_sen_line`) through the (at most :data:`FIT_POINTS`)
        stored points nearest along track (the first slots on a tie) among
        those within ``window`` of the stored point nearest to ``s_abs`` (the
        first slot on a tie), so that a few bad points cannot tilt it and a
        point beyond the seabed seen so far is judged by extrapolating it.

        Returns ``(z0, b, extra)``: the fitted depth at ``s_abs`` (m), the
        depth slope ``dz/dS`` (positive = deeper ahead) and the distance (m)
        from ``s_abs`` to the span of the points used (0 inside it); ``None``
        when no stored point lies within ``window`` or with fewer than
        :data:`~components.extractor.robust.MIN_LINE_POINTS` points (no basis for a
        judgement)."""
        S: cython.double[::1] = self._S
        Z: cython.double[::1] = self._Z
        D: cython.double[::1] = self._D
        X: cython.double[::1] = self._X
        Zc: cython.double[::1] = self._Zc
        n: cython.Py_ssize_t = self._n
        best = _INF
        ic = -1
        for j in range(n):                 # window centre: the stored point nearest to s_abs
            d = abs(S[j] - s_abs)
            if d < best:
                best = d
                ic = j
        if ic < 0:                         # none stored, or every one forgotten
            return None
        centre = S[ic]
        if abs(centre - s_abs) > window:
            return None
        k = 0
        for j in range(n):
            if abs(S[j] - centre) <= window:
                x = S[j] - s_abs
                d = abs(x)
                if k == _FIT and not d < D[_FIT - 1]:
                    continue               # FIT_POINTS nearer ones (or as near, in earlier slots) are kept
                # insert after the kept points as near or nearer (a stable sort by |x|)
                i = k if k < _FIT else _FIT - 1
                while i > 0 and D[i - 1] > d:
                    D[i] = D[i - 1]
                    X[i] = X[i - 1]
                    Zc[i] = Zc[i - 1]
                    i -= 1
                D[i] = d
                X[i] = x
                Zc[i] = Z[j]
                if k < _FIT:
                    k += 1
        ok, z0, b = _theil_sen(X, Zc, k, slope_max, self._W)
        if not ok:
            return None
        lo = _INF
        hi = -_INF
        for i in range(k):
            lo = X[i] if X[i] < lo else lo
            hi = X[i] if X[i] > hi else hi
        return z0, b, (lo if lo > 0.0 else (-hi if hi < 0.0 else 0.0))

    @cython.locals(j=cython.Py_ssize_t, x=cython.double)
    def forget_near(self, s_abs: cython.double, z_new: cython.double, b: cython.double, den: cython.double,
                    tol: cython.double, window: cython.double) -> None:
        """Forget the stored points within ``window`` of ``s_abs`` whose
        range residual against the line through ``(s_abs, z_new)`` of depth
        slope ``b`` exceeds ``tol`` (the seabed changed there)."""
        S: cython.double[::1] = self._S
        Z: cython.double[::1] = self._Z
        for j in range(self._n):
            x = S[j] - s_abs              # a forgotten point (inf) is never near
            if x >= -window and x <= window and abs(Z[j] - z_new - b * x) / den > tol:
                S[j] = _INF

    @cython.locals(j=cython.Py_ssize_t, rel=cython.double, v=cython.double, best=cython.double)
    def envelope(self, s0: cython.double, horizon: cython.double, tan_climb: cython.double):
        """``min_j (z_j + tan_climb (S_j - s0))`` over the stored points with
        ``0 <= S_j - s0 <= horizon`` (m); ``None`` when there is none."""
        S: cython.double[::1] = self._S
        Z: cython.double[::1] = self._Z
        best = _INF
        for j in range(self._n):
            rel = S[j] - s0
            if rel >= 0.0 and rel <= horizon:
                v = rel * tan_climb + Z[j]
                best = v if v < best else best
        return None if best == _INF else best
