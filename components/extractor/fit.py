# cython: boundscheck=False, wraparound=False, initializedcheck=False
"""The seabed estimator's per-ping work (``method = 1``): the memory of accepted hit
points, the gate (E3), the weighted fit (E1)-(E2) with its Huber reweighting and the
climb envelope (E4) of :mod:`components.extractor.estimator`. Cython's pure-Python
mode (:mod:`components._compiled`): the compiled copy gives the same numbers to the
last bit. Flat ``array('d')`` tables allocated once; a ping loops over the slice of
the last ``fit_memory`` seconds, allocating nothing per point."""
import math
from array import array

try:
    import cython
except ImportError:               # no Cython here: the same code as plain Python
    from .. import _cython_shim as cython

if cython.compiled:
    from cython.cimports.libc.math import cos, exp, sin, sqrt
else:
    from math import cos, exp, sin, sqrt

from .obstacle_check import ObstacleCheck
from .hits import climb_geometry, geometry_weight
from .normal_equations import collinear, leverage, solve_e1
from .robust import CONFIRM_PINGS, GRAZING
from .estimator import (CAPACITY, CURVATURE_MAX, ENVELOPE_NOISE, HUBER_K, INV_S_SCALE, LINE_RIDGE, MIN_POINTS,
                        MIN_POINTS_CURVED, PLAUSIBLE_DEPTH, S_SCALE, SeabedFit)

__all__ = ["SeabedEstimator", "solve_e1", "COMPILED"]

COMPILED = cython.compiled
"""True when this is the compiled copy."""

# the same values as C constants of the compiled copy
_N = cython.declare(cython.Py_ssize_t, 2 * CAPACITY)     # columns of the point table
_CAP = cython.declare(cython.Py_ssize_t, CAPACITY)
_MIN_POINTS = cython.declare(cython.Py_ssize_t, MIN_POINTS)
_MIN_CURVED = cython.declare(cython.Py_ssize_t, MIN_POINTS_CURVED)
_INV_S = cython.declare(cython.double, INV_S_SCALE)
_GRAZING = cython.declare(cython.double, GRAZING)
_CONFIRM_PINGS = cython.declare(cython.Py_ssize_t, CONFIRM_PINGS)
_INF = cython.declare(cython.double, math.inf)
# rows of the point table (offsets into one flat array of 6 x _N values)
_X = cython.declare(cython.Py_ssize_t, 0)               # north (m)
_Y = cython.declare(cython.Py_ssize_t, 2 * CAPACITY)    # east (m)
_Z = cython.declare(cython.Py_ssize_t, 4 * CAPACITY)    # seabed depth (m)
_TF = cython.declare(cython.Py_ssize_t, 6 * CAPACITY)   # ping time if the fit uses the point, else -inf
_T = cython.declare(cython.Py_ssize_t, 8 * CAPACITY)    # ping time (s); -inf once forgotten
_TMAX = cython.declare(cython.Py_ssize_t, 10 * CAPACITY)  # latest ping time among points 0..k
_G = cython.declare(cython.Py_ssize_t, 12 * CAPACITY)   # weight of the point's range sensitivity (E2)
# rows of the work table (one ping's slice of the point table, column i = point j0 + i)
_S = cython.declare(cython.Py_ssize_t, 0)               # along track (m)
_C = cython.declare(cython.Py_ssize_t, 2 * CAPACITY)    # across track (m)
_W = cython.declare(cython.Py_ssize_t, 4 * CAPACITY)    # (E2) weight of a fit point; -1 for others
_R = cython.declare(cython.Py_ssize_t, 6 * CAPACITY)    # |residual| of a fit point from the first fit


@cython.cclass
class SeabedEstimator:
    """Memory of accepted hit points and the local seabed fit; ``params``: the
    extractor's :class:`components.extractor.ExtractorParams`; ``window``: an
    :class:`components.extractor.window.AdaptiveWindow` (E1w) or None. The point table
    holds the stored points in storage order (columns ``0 .. n - 1``, rows
    ``_X`` .. ``_G``); it fills up to 2 :data:`CAPACITY` columns, then the
    newest CAPACITY move down. :meth:`update_fit` leaves the slice's along-
    and across-track coordinates in the work table for :meth:`envelope`.
    """

    _p: object              # the extractor's parameters
    _win: object            # the adaptive window (E1w, components.extractor.window) or None: the fixed one
    _brk: object            # the slope-break test (E1k, components.extractor.kink) or None
    _A: object              # the point table, array('d') of 7 rows x _N
    _P: object              # the work table, array('d') of 4 rows x _N
    _M: object              # normal matrix (upper triangle) of the last fit, then of the one being made
    _n: cython.Py_ssize_t   # stored points (columns in use)
    _j0: cython.Py_ssize_t  # first column and length of the last update_fit's slice
    _m: cython.Py_ssize_t
    _dropped: cython.Py_ssize_t     # points moved out of the table so far
    _rejected: list         # per beam: [(its return count, X, Y, Z), ...] of its recently rejected returns
    _obstacles: object      # closer returns held back from the envelope until confirmed (E3b)
    _fit: object            # the last SeabedFit, or None
    _rejected_outliers: cython.Py_ssize_t
    _restarts: cython.Py_ssize_t
    _inv_tau: cython.double
    _inv_cross2: cython.double
    _huber: cython.double
    _base: cython.double
    _ksig: cython.double
    _geo: cython.bint
    _noise: cython.double
    _climb: cython.double
    _line: cython.bint      # this ping's fit is a line (E1's order, decided on its first pass)
    _fx: cython.double      # the last fit: frame, coefficients, span (while _fit is not None)
    _fy: cython.double
    _fc: cython.double
    _fs: cython.double
    _f0: cython.double
    _f1: cython.double
    _f2: cython.double
    _f3: cython.double
    _fsmin: cython.double
    _fsmax: cython.double

    def __init__(self, params, window=None, slope_break=None):
        p = self._p = params
        self._win, self._brk = window, slope_break
        self._inv_tau, self._inv_cross2 = 1.0 / p.fit_age_tau, 1.0 / (p.fit_cross * p.fit_cross)
        self._huber = HUBER_K * p.outlier_sigma
        self._ksig = p.outlier_gate * p.outlier_sigma
        self._base = self._ksig + p.outlier_margin
        self._geo = p.fit_geometry_weight != 0
        self._noise = ENVELOPE_NOISE * p.outlier_sigma
        self._climb = p.preview_climb_deg * math.pi / 180.0
        self._obstacles = ObstacleCheck(p.obstacle_confirm)
        self._A, self._P = array("d", bytes(8 * 7 * _N)), array("d", bytes(8 * 4 * _N))
        self._M = array("d", bytes(8 * 20))
        self.reset()

    def reset(self) -> None:
        """Forget every point and the fit."""
        self._n = self._j0 = self._m = 0
        self._fit = None
        self._rejected = [[], [], []]
        self._obstacles.reset()
        self._dropped = self._rejected_outliers = self._restarts = 0

    @property
    def fit(self):
        """The last :class:`SeabedFit` (None before the first, after a restart)."""
        return self._fit

    @property
    def rejected_outliers(self) -> int:
        """Returns rejected by the gate (E3) so far."""
        return self._rejected_outliers

    @property
    def restarts(self) -> int:
        """Times the memory was cleared after an implausible fit."""
        return self._restarts

    @property
    def stored(self) -> int:
        """Columns of the point table in use (at most 2 :data:`CAPACITY`)."""
        return self._n

    @cython.locals(k=cython.Py_ssize_t, r=cython.Py_ssize_t)
    @cython.cfunc
    def _store(self, A: cython.double[::1], X: cython.double, Y: cython.double, Z: cython.double,
               t: cython.double, fit: cython.bint, g: cython.double, env: cython.bint) -> cython.Py_ssize_t:
        """Store a point in ``A`` for the fit and/or the envelope; returns its number (column + dropped)."""
        n: cython.Py_ssize_t = self._n
        if n == _N:                        # full: keep the newest CAPACITY
            for r in range(0, 7 * _N, _N):
                for k in range(_CAP):
                    A[r + k] = A[r + n - _CAP + k]
            n = _CAP
            self._dropped += _N - _CAP
        A[_X + n], A[_Y + n], A[_Z + n] = X, Y, Z
        A[_TF + n] = t if fit else -_INF
        A[_T + n] = t if env else -_INF
        A[_G + n] = g
        A[_TMAX + n] = t if n == 0 or t > A[_TMAX + n - 1] else A[_TMAX + n - 1]
        self._n = n + 1
        return n + self._dropped

    @cython.locals(k=cython.Py_ssize_t, j=cython.Py_ssize_t)
    def _confirmed(self, points, t: cython.double) -> None:
        """Confirmed returns (E3b) count for the envelope: stored ones from now on, rejected ones stored."""
        A: cython.double[::1] = self._A
        refs = self._obstacles.refs
        for k in range(len(points)):
            j = refs[k]
            if j < 0:
                q = points[k]
                self._store(A, q[0], q[1], q[2], t, False, 1.0, True)
            elif j >= self._dropped:
                j -= self._dropped
                A[_T + j] = A[_TF + j]

    @cython.locals(dx=cython.double, dy=cython.double, ds=cython.double, j=cython.Py_ssize_t)
    @cython.cfunc
    def _forget_near(self, X: cython.double, Y: cython.double, Z: cython.double, b: cython.double,
                     den: cython.double, tol: cython.double) -> cython.void:
        """Drop stored points within ``outlier_window`` of (X, Y) that disagree with a confirmed new one."""
        A: cython.double[::1] = self._A
        w: cython.double = self._p.outlier_window
        cp: cython.double = self._fc
        sp: cython.double = self._fs
        j0: cython.Py_ssize_t = self._n - _CAP if self._n > _CAP else 0
        for j in range(j0, self._n):
            dx = A[_X + j] - X
            dy = A[_Y + j] - Y
            ds = dx * cp + dy * sp
            if abs(ds) <= w and abs(dy * cp - dx * sp) <= w and abs(A[_Z + j] - Z - b * ds) / den > tol:
                A[_TF + j] = -_INF
                A[_T + j] = -_INF

    @cython.locals(i=cython.Py_ssize_t, X=cython.double, Y=cython.double, Z=cython.double,
                   phi=cython.double, zp=cython.double, b=cython.double, den=cython.double,
                   s=cython.double, dx=cython.double, dy=cython.double, extra=cython.double,
                   dsc=cython.double, ok=cython.bint, agree=cython.Py_ssize_t, need=cython.Py_ssize_t,
                   b1=cython.double, lev=cython.double, env=cython.bint, ref=cython.Py_ssize_t, g=cython.double)
    def gate(self, hits, t: cython.double, x: cython.double = 0.0, y: cython.double = 0.0,
             z: cython.double = math.nan) -> list:
        """Judge each new hit ``(i, X, Y, Z, phi)`` of the vehicle at ``(x, y, z)`` against the last fit
        (E3); stores the accepted ones, returns their beams; a closer one counts once confirmed (E3b)."""
        base: cython.double = self._base
        p = self._p
        slope_k: cython.double = p.outlier_slope
        confirm: cython.Py_ssize_t = p.outlier_confirm
        confirm_closer: cython.Py_ssize_t = p.outlier_confirm_closer
        gate_on: cython.bint = p.outlier_gate > 0.0
        at_once: cython.bint = p.obstacle_confirm == 0
        judge: cython.bint = self._fit is not None and gate_on
        A: cython.double[::1] = self._A
        M: cython.double[::1] = self._M
        ksig: cython.double = self._ksig
        noise: cython.double = self._noise
        margin: cython.double = base - ksig
        ping: cython.Py_ssize_t
        accepted = []
        for hit in hits:
            i, X, Y, Z, phi = hit
            ping = self._obstacles.returned(i)   # the beam's own clock: a missing return is no evidence
            if z == z:                     # the ray from the vehicle at (x, y, z): free water (E3b)
                self._obstacles.ray(x, y, z, X, Y, Z, base)
            if not judge:
                ok, zp, b, den = True, Z, 0.0, 1.0
            else:
                # the fit's depth (E1) at the hit and its along-track coordinate
                dx = X - self._fx
                dy = Y - self._fy
                s = dx * self._fc + dy * self._fs
                zp = self._f0 + s * (self._f1 + self._f2 * s) + self._f3 * (-dx * self._fs + dy * self._fc)
                b = self._f1    # |a1| <= slope_max: a steeper fit is refused
                den = sin(phi) - b * cos(phi)
                den = den if den > _GRAZING else _GRAZING
                extra = s - self._fsmax if s > self._fsmax else (self._fsmin - s if s < self._fsmin else 0.0)
                # the fit's own depth variance at the hit, sigma^2 q (q = B^T M^-1 B, E3)
                b1 = s * _INV_S
                lev = leverage(M[0], M[1], M[2], M[3], M[4], M[5], M[6], M[7], M[8], M[9],
                             1.0, b1, b1 * b1, -dx * self._fs + dy * self._fc)
                ok = abs(Z - zp) / den <= ksig * sqrt(1.0 + lev / (den * den)) + margin + slope_k * extra  # (E3)
            history = [h for h in self._rejected[i] if ping - h[0] <= _CONFIRM_PINGS]
            if not ok:
                agree = 0
                for h in history:
                    dsc = (X - h[1]) * self._fc + (Y - h[2]) * self._fs
                    if abs(Z - h[3] - b * dsc) / den <= base:
                        agree += 1
                need = confirm_closer if Z < zp else confirm
                ok = agree >= need
                if ok:
                    self._forget_near(X, Y, Z, b, den, base)
            if ok:
                accepted.append(i)
                self._rejected[i] = []
                # > ENVELOPE_NOISE sigma above the fit: for the envelope once confirmed (E3b); unjudged: never
                env = (judge and zp - Z <= noise) or not gate_on or (at_once and not judge)
                g = geometry_weight(phi, self._f1 if self._fit is not None else 0.0) if self._geo else 1.0
                ref = self._store(A, X, Y, Z, t, True, g, env)
                if env:
                    self._obstacles.accepted(ping, i)
                elif judge:
                    self._confirmed(self._obstacles.observe(ping, i, X, Y, Z, x, y, base, ref, z), t)
            else:
                self._rejected_outliers += 1
                history.append((ping, X, Y, Z))
                self._rejected[i] = history
                if Z < zp:   # closer than the fit: a possible obstacle, for the envelope once confirmed
                    self._confirmed(self._obstacles.observe(ping, i, X, Y, Z, x, y, base, -1, z), t)
        return accepted

    @cython.locals(i=cython.Py_ssize_t, j=cython.Py_ssize_t, dx=cython.double, dy=cython.double,
                   s=cython.double, c=cython.double, z=cython.double, tf=cython.double, ok=cython.bint,
                   a0=cython.double, a1=cython.double, a2=cython.double, a3=cython.double, gap=cython.double,
                   reach=cython.double)
    def update_fit(self, x: cython.double, y: cython.double, psi: cython.double, t: cython.double):
        """Fit eq (E1) around the vehicle at (x, y) heading psi at time t;
        ``None`` (and :attr:`fit` unchanged) when too few points support it."""
        A: cython.double[::1] = self._A
        P: cython.double[::1] = self._P
        cp: cython.double = cos(psi)
        sp: cython.double = sin(psi)
        p = self._p
        tmin: cython.double = t - p.fit_memory
        lo: cython.double = -p.fit_behind
        hi: cython.double = p.fit_ahead
        inv_tau: cython.double = self._inv_tau
        inv_cross2: cython.double = self._inv_cross2
        n: cython.Py_ssize_t = self._n
        j0: cython.Py_ssize_t = self._first_young(A, n, tmin)
        m: cython.Py_ssize_t = n - j0 if n > j0 else 0
        k: cython.Py_ssize_t = 0
        smin: cython.double = _INF
        smax: cython.double = -_INF
        zmin: cython.double = _INF
        zmax: cython.double = -_INF
        tnew: cython.double = -_INF
        self._j0 = j0
        self._m = m
        # the slice of the last fit_memory seconds: along / across track of every point
        # (rotate (X - x, Y - y) by -psi); (E2) weights of the fit points: within the
        # along-track window, used by the fit and young enough
        for i in range(m):
            j = j0 + i
            dx = A[_X + j] - x
            dy = A[_Y + j] - y
            s = cp * dx + sp * dy
            c = -sp * dx + cp * dy
            P[_S + i] = s
            P[_C + i] = c
            tf = A[_TF + j]
            if s >= lo and s <= hi and tf >= tmin:
                P[_W + i] = exp((tf - t) * inv_tau - (c * c) * inv_cross2) * A[_G + j]   # (E2)
                z = A[_Z + j]
                k += 1
                smin = s if s < smin else smin
                smax = s if s > smax else smax
                zmin = z if z < zmin else zmin
                zmax = z if z > zmax else zmax
                tnew = tf if tf > tnew else tnew
            else:
                P[_W + i] = -1.0
        if k < _MIN_POINTS:
            return None
        ok, a0, a1, a2, a3 = self._weighted_fit(A, P, j0, m, k < _MIN_CURVED, True)
        if not ok:                         # the points do not determine the fit (all weights ~0)
            return None
        if self._reweight(A, P, j0, m, a0, a1, a2, a3):
            ok, a0, a1, a2, a3 = self._weighted_fit(A, P, j0, m, k < _MIN_CURVED, False)
            if not ok:
                return None
        if self._brk is not None:          # (E1k) on the final weights and coefficients
            self._brk.find(A, P, self._M, j0, m, a0, a1, a2, a3)
        a1 = a1 / S_SCALE
        a2 = a2 / (S_SCALE * S_SCALE)
        gap = smin if smin > 0.0 else (-smax if smax < 0.0 else 0.0)    # points to the vehicle
        reach = PLAUSIBLE_DEPTH + gap * (abs(a1) + abs(a2) * gap)
        if abs(a1) > p.slope_max or abs(2.0 * a2) > CURVATURE_MAX \
                or not (zmin - reach <= a0 and a0 <= zmax + reach):
            self._restart(A, n, t)
            return None
        self._fx, self._fy, self._fc, self._fs = x, y, cp, sp
        M: cython.double[::1] = self._M
        for i in range(10):
            M[i] = M[10 + i]
        self._f0, self._f1, self._f2, self._f3 = a0, a1, a2, a3
        self._fsmin, self._fsmax = smin, smax
        fit = self._fit = SeabedFit(x, y, cp, sp, a0, a1, a2, a3, smin, smax, k, t - tnew)
        return fit

    @cython.locals(j=cython.Py_ssize_t, j0=cython.Py_ssize_t, hi=cython.Py_ssize_t)
    @cython.cfunc
    def _first_young(self, A: cython.double[::1], n: cython.Py_ssize_t, tmin: cython.double
                     ) -> cython.Py_ssize_t:
        """The first of the newest CAPACITY points that can be as young as ``tmin`` (bisection of TMAX)."""
        j0, hi = 0, n
        while j0 < hi:
            j = (j0 + hi) // 2
            if A[_TMAX + j] < tmin:
                j0 = j + 1
            else:
                hi = j
        return j0 if j0 > n - _CAP else n - _CAP

    @cython.locals(i=cython.Py_ssize_t, b1=cython.double, r=cython.double, rmax=cython.double, huber=cython.double)
    @cython.cfunc
    def _reweight(self, A: cython.double[::1], P: cython.double[::1], j0: cython.Py_ssize_t,
                  m: cython.Py_ssize_t, a0: cython.double, a1: cython.double, a2: cython.double,
                  a3: cython.double) -> cython.bint:
        """One Huber reweighting (scale outlier_sigma) of the first fit's
        residuals; False when all of them lie within HUBER_K outlier_sigma (the
        weights, and so the fit, stay)."""
        huber = self._huber
        rmax = 0.0
        for i in range(m):
            if P[_W + i] >= 0.0:
                b1 = P[_S + i] * _INV_S
                r = abs(A[_Z + j0 + i] - (a0 + a1 * b1 + a2 * (b1 * b1) + a3 * P[_C + i])) * A[_G + j0 + i]
                P[_R + i] = r
                rmax = r if r > rmax else rmax
        if not rmax > huber:
            return False
        for i in range(m):
            if P[_W + i] >= 0.0:
                r = P[_R + i]
                r = huber / (r if r > 1e-12 else 1e-12)
                P[_W + i] *= r if r < 1.0 else 1.0
        return True

    @cython.locals(j=cython.Py_ssize_t)
    @cython.cfunc
    def _restart(self, A: cython.double[::1], n: cython.Py_ssize_t, t: cython.double):
        """The stored points contradict each other (e.g. a host that fed all-zero
        inputs before the first exchange): start again from this ping's hits."""
        for j in range(n):
            if A[_T + j] < t and A[_TF + j] < t:
                A[_TF + j] = -_INF
                A[_T + j] = -_INF
        self._fit = None
        self._restarts += 1

    @cython.locals(i=cython.Py_ssize_t, w=cython.double, b1=cython.double, b2=cython.double,
                   c=cython.double, z=cython.double, wb=cython.double, m00=cython.double, m01=cython.double,
                   m02=cython.double, m03=cython.double, m11=cython.double, m12=cython.double,
                   m13=cython.double, m22=cython.double, m23=cython.double, m33=cython.double,
                   r0=cython.double, r1=cython.double, r2=cython.double, r3=cython.double)
    @cython.cfunc
    def _weighted_fit(self, A: cython.double[::1], P: cython.double[::1], j0: cython.Py_ssize_t,
                      m: cython.Py_ssize_t, few: cython.bint, decide: cython.bint
                      ) -> tuple[cython.bint, cython.double, cython.double, cython.double, cython.double]:
        """(E1) by weighted least squares over the slice's fit points (``w >= 0``): ``M b = r``,
        ``M = sum w B B^T`` (kept in ``_M[10:]``), ``r = sum w z B``, ``B = (1, s / S_SCALE, (s /
        S_SCALE)^2, c)``, solved by :func:`solve_e1`; ``(ok, b0, b1, b2, b3)`` in the scaled coordinates.
        A ``decide`` pass sets whether it is a line (``few`` points, :func:`collinear`); or the window's."""
        if self._win is not None:      # (E1w): every window, each with D24's order for its own points
            return self._win.fit(A, P, self._M, j0, m, decide)
        m00 = m01 = m02 = m03 = m11 = m12 = m13 = m22 = m23 = m33 = r0 = r1 = r2 = r3 = 0.0
        for i in range(m):
            w = P[_W + i]
            if w < 0.0:
                continue
            b1 = P[_S + i] * _INV_S
            b2 = b1 * b1
            c = P[_C + i]
            z = A[_Z + j0 + i]
            m00 += w
            m01 += w * b1
            m02 += w * b2
            m03 += w * c
            r0 += w * z
            wb = b1 * w
            m11 += wb * b1
            m12 += wb * b2
            m13 += wb * c
            r1 += wb * z
            wb = b2 * w
            m22 += wb * b2
            m23 += wb * c
            r2 += wb * z
            wb = c * w
            m33 += wb * c
            r3 += wb * z
        if decide:   # (E1): a line where too few points to check a curvature cannot tell it from the slope
            self._line = few and collinear(m00, m01, m02, m03, m11, m12, m13, m22, m23, m33)
        m22 += LINE_RIDGE * m00 if self._line else 0.0
        M: cython.double[::1] = self._M
        M[10], M[11], M[12], M[13], M[14] = m00, m01, m02, m03, m11
        M[15], M[16], M[17], M[18], M[19] = m12, m13, m22, m23, m33
        return solve_e1(m00, m01, m02, m03, m11, m12, m13, m22, m23, m33, r0, r1, r2, r3)

    @cython.locals(radius=cython.double, s_arc=cython.double, tg=cython.double, s=cython.double,
                   c=cython.double, q=cython.double, rise=cython.double, v=cython.double,
                   i=cython.Py_ssize_t, j=cython.Py_ssize_t)
    def envelope(self, t: cython.double, u: cython.double, a1: cython.double):
        """Eq (E4) over the stored points ahead (coordinates of the last
        :meth:`update_fit`, same ping); ``a1`` the fitted depth slope at the
        vehicle. ``(z_env, f'(s))`` at the binding point (the envelope's rate is
        ``v (a1 - f')`` at along-track speed ``v``); ``None`` with none ahead."""
        A: cython.double[::1] = self._A
        P: cython.double[::1] = self._P
        p = self._p
        tmin: cython.double = t - p.fit_memory
        horizon: cython.double = p.preview_horizon
        cross: cython.double = p.fit_cross
        noise: cython.double = self._noise
        radius, s_arc, _, tg = climb_geometry(u, a1, p.preview_curvature_gain, self._climb)
        r2: cython.double = radius * radius
        best: cython.double = _INF
        sb: cython.double = 0.0
        found: cython.bint = False
        for i in range(self._m):
            s = P[_S + i]
            j = self._j0 + i
            if not (s > 0.0 and s <= horizon and A[_T + j] >= tmin):
                continue
            c = P[_C + i]
            if abs(c) > cross:             # further across the track than fit_cross: does not count
                continue
            # f(s) on the arc and on the line; (E4) with the path's slope a1 removed
            q = s if s < s_arc else s_arc
            rise = radius - sqrt(r2 - q * q)
            rise += (s - s_arc if s > s_arc else 0.0) * tg
            v = A[_Z + j] - a1 * s
            v += rise
            # a point the fit accepted lies within its noise of the fit: it binds the
            # envelope only when it is more than ENVELOPE_NOISE sigma shallower than
            # the path (a feature the fit cannot follow); an obstacle point binds at once
            if A[_TF + j] >= tmin:
                v += noise
            if v < best:
                best = v
                sb = s
                found = True
        if not found:
            return None
        return best, (sb / sqrt(r2 - sb * sb) if sb < s_arc else tg)
