# cython: boundscheck=False, wraparound=False, initializedcheck=False
"""A slope break behind the vehicle (E1k, ``fit_break = 1``).

The quadratic of (E1) over the window ``-fit_behind .. fit_ahead`` rounds a
slope break (the foot or the crest of a ridge, a step's edges, a canyon's
rims and floor) over the whole window. Ahead of the vehicle that rounding is
what any path has to fly, but once the vehicle has passed the break the
points behind it keep pulling the depth and slope under the vehicle towards
the old slope for as long as they stay in the window: 15 m behind at the
default window, 7 s at 2 m/s.

The test is a segmented regression with the break's form known: to (E1)'s
basis ``B = (1, s, s², c)`` (scaled as the fit's) add the hinge ``h(s) =
max(0, s_k - s)`` of a candidate break ``s_k`` behind the vehicle. Only the
points behind ``s_k`` carry it, so they still hold the depth at the break
(the model is continuous there) but no longer the slope after it. With the
fit's own weights ``w`` (E2, after its Huber reweighting), residuals ``r``
and normal matrix ``M``, the hinge's least-squares coefficient and the drop
of the weighted residual sum it brings follow from the Schur complement of
``M``:

    g = M^-1 m_h,   D = m_hh - m_h^T g,   beta = (sum w h r) / D,
    dRSS = (sum w h r)^2 / D                                         (E1k)

``m_h = sum w h B``, ``m_hh = sum w h²``; the quadratic part of the model
after the break is ``a - g beta``. The break is the candidate ``s_k = 0,
-KINK_STEP, ...`` with the largest dRSS among those that leave at least
KINK_MIN_POINTS points spanning KINK_MIN_SPAN on either side, and it is
taken only when it passes an F test against the scatter that remains,

    dRSS (n_eff - 5) / max(RSS - dRSS, SIGMA_FLOOR² sum w) > F_BREAK,

``n_eff = (sum w)² / sum w²``, and when the hinge explains more than a
cubic term ``s³`` over all the points would (the same Schur complement with
``h = s³``): a break, not a smooth bend. On a seabed the quadratic
describes, under range noise, the hinge fits only noise and the test fails;
a break drops the residuals by far more. The floor is the placement error of
a hit on a noiseless sounder (E1w's). On a sinusoid the cubic term does as
well as a hinge, and the full window stays.

The command then takes the depth, slope and curvature at the vehicle from
the quadratic part after the break, phased in over the first KINK_MIN_SPAN
metres behind the vehicle, ``a - lambda g beta`` with ``lambda = min(1,
-s_k / KINK_MIN_SPAN)``: the command's slope turns over about two pings
rather than in one step as the break passes under the vehicle. The fit's
record (the gate E3, the envelopes, the plausibility check) stays (E1)'s.

Cython's pure-Python mode (:mod:`components._compiled`); one pass over the
fit's points per candidate, nothing allocated per ping.
"""
from array import array

try:
    import cython
except ImportError:               # no Cython here: the same code as plain Python
    from .. import _cython_shim as cython

from .normal_equations import solve_e1
from .estimator import CAPACITY, INV_S_SCALE
from .window import SIGMA_FLOOR

__all__ = ["SlopeBreak", "KINK_STEP", "KINK_MIN_POINTS", "KINK_MIN_SPAN", "F_BREAK", "COMPILED"]

COMPILED = cython.compiled
"""True when this is the compiled copy."""

#: Spacing of the candidate breaks behind the vehicle (m): a ping's travel at 2 m/s.
KINK_STEP = 1.0
#: Each side of a candidate break needs this many fit points ...
KINK_MIN_POINTS = 4
#: ... spanning at least this far along track (m), so that they fix a slope of their own.
KINK_MIN_SPAN = 3.0
#: Threshold of the F statistic of the one added coefficient: the 99.9 % point
#: of F(1, 30) is 13.3, and the largest of about ten nested candidates exceeds
#: a single one's.
F_BREAK = 20.0

_INV_S = cython.declare(cython.double, INV_S_SCALE)
_FLOOR2 = cython.declare(cython.double, SIGMA_FLOOR * SIGMA_FLOOR)
_STEP = cython.declare(cython.double, KINK_STEP)
_MIN_N = cython.declare(cython.Py_ssize_t, KINK_MIN_POINTS)
_MIN_SPAN = cython.declare(cython.double, KINK_MIN_SPAN)
_F = cython.declare(cython.double, F_BREAK)
# the layout of components.extractor.fit's tables: rows of its work table P (one
# ping's slice, column i = point j0 + i) and of its point table A
_S = cython.declare(cython.Py_ssize_t, 0)               # along track (m)
_C = cython.declare(cython.Py_ssize_t, 2 * CAPACITY)    # across track (m)
_W = cython.declare(cython.Py_ssize_t, 4 * CAPACITY)    # (E2) weight of a fit point; -1 for others
_Z = cython.declare(cython.Py_ssize_t, 4 * CAPACITY)    # A: seabed depth (m)


@cython.cclass
class SlopeBreak:
    """Looks for a slope break behind the vehicle in each ping's fit (E1k);
    called by :class:`components.extractor.fit.SeabedEstimator` after (E1).
    After :meth:`find`, :attr:`found` tells whether one was taken, and
    :attr:`a0`, :attr:`a1`, :attr:`a2` are the depth (m), slope (1) and half
    curvature (1/m) under the vehicle of the model after it (E1's when none
    was)."""

    _found: cython.bint
    _a0: cython.double
    _a1: cython.double
    _a2: cython.double
    _sk: cython.double
    _f: cython.double
    _cubic: cython.double
    _best: cython.double
    _rss: cython.double     # this ping's sums (_scatter) and the last column's Schur terms (_drop)
    _sw: cython.double
    _sww: cython.double
    _smin: cython.double
    _g0: cython.double
    _g1: cython.double
    _g2: cython.double
    _beta: cython.double
    _r: object              # the fit points' residuals of this ping (E1's), array('d') allocated once

    def __init__(self):
        self._r = array("d", bytes(8 * 2 * CAPACITY))
        self.reset()

    def reset(self) -> None:
        self._found = False
        self._a0 = self._a1 = self._a2 = self._sk = self._f = self._cubic = self._best = 0.0
        self._rss = self._sw = self._sww = self._smin = self._g0 = self._g1 = self._g2 = self._beta = 0.0

    @property
    def found(self) -> bool:
        """True when the last fit had a break behind the vehicle."""
        return self._found

    @property
    def a0(self) -> float:
        """Seabed depth under the vehicle (m) after the break."""
        return self._a0

    @property
    def a1(self) -> float:
        """Depth slope along track (1) after the break."""
        return self._a1

    @property
    def a2(self) -> float:
        """Half the along-track curvature (1/m) after the break."""
        return self._a2

    @property
    def s_break(self) -> float:
        """Along-track position (m) of the best candidate break (<= 0)."""
        return self._sk

    @property
    def drops(self):
        """(the best hinge's, the cubic term's) drop of the weighted residual sum."""
        return self._best, self._cubic

    @property
    def f_statistic(self) -> float:
        """Its F statistic (0 when no candidate had support on both sides)."""
        return self._f

    def find(self, A: cython.double[::1], P: cython.double[::1], M: cython.double[::1], j0: cython.Py_ssize_t,
             m: cython.Py_ssize_t, b0: cython.double, b1: cython.double, b2: cython.double,
             b3: cython.double) -> cython.bint:
        """(E1k) on the fit just made: ``A`` the point table, ``P`` the work
        table of the ping's slice ``j0 .. j0 + m - 1``, ``M[10:20]`` the fit's
        normal matrix, ``b0 .. b3`` its coefficients (scaled coordinates);
        the result is kept in unscaled units. Returns :attr:`found`."""
        cubic: cython.double = self._scatter(A, P, M, j0, m, b0, b1, b2, b3)
        self._found = False
        self._a0, self._a1, self._a2 = b0, b1 * _INV_S, b2 * _INV_S * _INV_S
        self._sk = self._f = 0.0
        if not self._sww > 0.0:
            return False
        best: cython.double = 0.0
        beta: cython.double = 0.0
        k0: cython.double = 0.0
        k1: cython.double = 0.0
        k2: cython.double = 0.0
        d: cython.double
        sk: cython.double = 0.0
        while sk - _MIN_SPAN >= self._smin:
            d = self._hinge(P, M, m, sk)
            if d > best:
                best, beta, k0, k1, k2 = d, self._beta, self._g0, self._g1, self._g2
                self._sk = sk
            sk -= _STEP
        self._best, self._cubic = best, cubic
        n_eff: cython.double = self._sw * self._sw / self._sww
        if not (best > 0.0 and n_eff > 5.0):
            return False
        rest: cython.double = self._rss - best
        rest = rest if rest > _FLOOR2 * self._sw else _FLOOR2 * self._sw
        self._f = best * (n_eff - 5.0) / rest
        if self._f <= _F or best <= cubic:     # no break, or a smooth bend (a cubic's) fits as well
            return False
        self._found = True
        lam: cython.double = -self._sk / _MIN_SPAN      # phased in over the first KINK_MIN_SPAN behind
        lam = lam if lam < 1.0 else 1.0
        self._a0 = b0 - lam * k0 * beta
        self._a1 = (b1 - lam * k1 * beta) * _INV_S
        self._a2 = (b2 - lam * k2 * beta) * _INV_S * _INV_S
        return True

    @cython.locals(i=cython.Py_ssize_t, w=cython.double, s=cython.double, q=cython.double, r=cython.double,
                   h=cython.double, wh=cython.double, hr=cython.double, h0=cython.double, h1=cython.double,
                   h2=cython.double, h3=cython.double, hh=cython.double)
    @cython.cfunc
    def _scatter(self, A: cython.double[::1], P: cython.double[::1], M: cython.double[::1],
                 j0: cython.Py_ssize_t, m: cython.Py_ssize_t, b0: cython.double, b1: cython.double,
                 b2: cython.double, b3: cython.double) -> cython.double:
        """The fit points' weighted residual sum, sum of weights and of their
        squares, smallest along-track position (kept), and the drop a cubic
        term over all of them would bring (returned): a smooth bend's; the
        residuals kept for :meth:`_hinge`."""
        R: cython.double[::1] = self._r
        self._rss = self._sw = self._sww = 0.0
        hr = h0 = h1 = h2 = h3 = hh = 0.0
        self._smin = 1e300
        for i in range(m):
            w = P[_W + i]
            if w < 0.0:
                continue
            s = P[_S + i]
            q = s * _INV_S
            r = A[_Z + j0 + i] - (b0 + b1 * q + b2 * q * q + b3 * P[_C + i])
            R[i] = r
            self._rss += w * r * r
            h = q * q * q
            wh = w * h
            hr += wh * r
            h0 += wh
            h1 += wh * q
            h2 += wh * q * q
            h3 += wh * P[_C + i]
            hh += wh * h
            self._sw += w
            self._sww += w * w
            self._smin = s if s < self._smin else self._smin
        return self._drop(M, hr, h0, h1, h2, h3, hh)

    @cython.locals(i=cython.Py_ssize_t, n_b=cython.Py_ssize_t, n_a=cython.Py_ssize_t, w=cython.double,
                   s=cython.double, q=cython.double, h=cython.double, wh=cython.double, lo=cython.double,
                   hi=cython.double, hr=cython.double, h0=cython.double, h1=cython.double, h2=cython.double,
                   h3=cython.double, hh=cython.double)
    @cython.cfunc
    def _hinge(self, P: cython.double[::1], M: cython.double[::1], m: cython.Py_ssize_t,
               sk: cython.double) -> cython.double:
        """(E1k)'s drop of the residual sum for the break at ``sk`` (0 without
        KINK_MIN_POINTS points spanning KINK_MIN_SPAN on either side)."""
        R: cython.double[::1] = self._r
        n_b = n_a = 0
        hr = h0 = h1 = h2 = h3 = hh = 0.0
        lo = hi = sk
        for i in range(m):
            w = P[_W + i]
            if w < 0.0:
                continue
            s = P[_S + i]
            if s >= sk:
                n_a += 1
                hi = s if s > hi else hi
                continue
            q = s * _INV_S
            h = (sk - s) * _INV_S
            wh = w * h
            hr += wh * R[i]
            h0 += wh
            h1 += wh * q
            h2 += wh * q * q
            h3 += wh * P[_C + i]
            hh += wh * h
            n_b += 1
            lo = s if s < lo else lo
        if n_b >= _MIN_N and n_a >= _MIN_N and sk - lo >= _MIN_SPAN and hi - sk >= _MIN_SPAN:
            return self._drop(M, hr, h0, h1, h2, h3, hh)
        return 0.0

    @cython.locals(ok=cython.bint, g3=cython.double, den=cython.double)
    @cython.cfunc
    def _drop(self, M: cython.double[::1], hr: cython.double, h0: cython.double, h1: cython.double,
              h2: cython.double, h3: cython.double, hh: cython.double) -> cython.double:
        """The drop ``(sum w h r)^2 / D`` of an added column with the sums
        ``hr = sum w h r``, ``h0 .. h3 = sum w h B``, ``hh = sum w h^2`` (Schur
        complement of ``M``); its coefficient and ``g = M^-1 m_h`` kept. 0 when
        the column adds nothing the fit's own could not (D ~ 0)."""
        ok, self._g0, self._g1, self._g2, g3 = solve_e1(M[10], M[11], M[12], M[13], M[14], M[15], M[16],
                                                        M[17], M[18], M[19], h0, h1, h2, h3)
        den = hh - (h0 * self._g0 + h1 * self._g1 + h2 * self._g2 + h3 * g3)
        if not (ok and den > 1e-9 * hh):
            return 0.0
        self._beta = hr / den
        return hr * hr / den
