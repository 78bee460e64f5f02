"""Seabed estimate from remembered sonar hits (the extractor's ``method = 1``).

The paper's extractor (eq 6-9) forms a slope from the three hit points of one
ping and forgets them. This estimator keeps the accepted hit points of the
last pings in the world frame and fits the local seabed to them, so that

* the depth under the vehicle comes from a fit through many hits instead of
  one slanted range (no bias from the nose-up pitch on a rising flank),
* the forward beam's preview (it hits 7-33 m ahead) is used for the slope
  and for a climb envelope ahead, and
* a ping without a valid return is bridged from the fit.

Geometry (north x, east y, depth z down; pitch theta nose-up; heading psi):
beam i at installation angle ``alpha_i`` with range ``d_i`` hits the seabed at

    X_i = x + d_i cos(alpha_i - theta) cos(psi)
    Y_i = y + d_i cos(alpha_i - theta) sin(psi)                 (eq 7, 3-D)
    Z_i = z + d_i sin(alpha_i - theta)

The fit is made at every ping in a frame centred on the vehicle along its
current heading: ``s = (X - x) cos psi + (Y - y) sin psi`` along track,
``c = -(X - x) sin psi + (Y - y) cos psi`` across. The local seabed model is

    Z(s, c) = a0 + a1 s + a2 s^2 + a3 c                          (E1)

fitted by weighted least squares to the stored points with
``-fit_behind <= s <= fit_ahead`` and ``age <= fit_memory``, weights

    w_j = exp(-age_j / fit_age_tau) exp(-(c_j / fit_cross)^2) r_j     (E2)

with ``r_j`` the robust (Huber) weight of point j's residual from the
unweighted fit (one reweighting; scale ``outlier_sigma``). Small ridge terms
hold ``a2`` and ``a3`` at 0 when the points do not determine them (a straight
track has no cross-track spread). A point old or far across carries little
weight, so on a turning track the points near the path dominate.

A fit steeper than ``slope_max``, curved more than ``CURVATURE_MAX`` or with
a depth under the vehicle outside the depths of its points is implausible
(the stored points contradict each other, e.g. after a host fed all-zero
inputs before its first exchange): the memory is cleared and the fit starts
again from the next hits.

Outliers: a new hit is compared with the last fit (world frame, so it is
valid after the vehicle moved); it is rejected when its *range* residual

    |Z_i - Z_fit(X_i, Y_i)| / max(sin phi_i - b cos phi_i, 0.25)
        > outlier_gate outlier_sigma + outlier_margin + outlier_slope extrapolation   (E3)

(``phi_i = alpha_i - theta``, ``b = a1`` the fitted depth slope; the
extrapolation is how far the point lies beyond the fitted span along
track). A rejected return closer than the fit (a possible obstacle) is kept
for the climb envelope (E4) at once, but not for the fit. A rejected return
is accepted after all when ``outlier_confirm``
(closer returns: ``outlier_confirm_closer``) rejected returns of the same beam
in the last 4 pings agree with it: a real change of the seabed repeats, a
spike does not; the stored points near it that contradict it are then
dropped. Stuck beams are rejected by the extractor before this stage.

Outputs of one fit (all at the vehicle, ``s = c = 0``): seabed depth ``a0``
(m), depth slope along track ``a1`` (1, positive = deeper ahead) and
curvature ``2 a2`` (1/m), plus the climb envelope over the stored points ahead

    z_env = min_j (Z_j + f(s_j)),   0 < s_j <= preview_horizon     (E4)

the shallowest depth from which the vehicle can still climb to the desired
altitude above every previewed point: ``f(s)`` is the rise over ``s`` metres
of a path that leaves level flight on a circular arc of radius
``R = 1 / (preview_curvature_gain u)`` (the vehicle's path curvature grows
with speed as the fin moment u^2 M_ds does, while the rate of turn needed
grows with u) until it reaches the climb slope gamma, then climbs straight:

    f(s) = R - sqrt(R^2 - s^2)                            for s < R sin(gamma)
    f(s) = R (1 - cos(gamma)) + (s - R sin(gamma)) tan(gamma)   beyond.

The estimator has bounded memory (the newest ``CAPACITY`` points count) and
a ping visits only the points of the last ``fit_memory`` seconds: the cost of
one ping does not grow with the length of the mission. The sums of the
normal equations of (E1) are formed once; the Huber reweighting corrects them
by the few points it down-weights instead of summing again.
"""
from __future__ import annotations

import bisect
import math
from typing import NamedTuple, Optional

import numpy as np

from .robust import CONFIRM_PINGS, GRAZING

__all__ = ["SeabedFit", "SeabedEstimator", "CAPACITY", "hit_points"]

#: Stored hit points: 3 beams x 120 pings (60 s at 2 Hz). The fit window and
#: fit_memory select far fewer; the ring only bounds memory and work.
CAPACITY = 360
#: Points the fit needs at least (a0, a1 and one more for a check).
MIN_POINTS = 3
#: Huber threshold in units of fit_sigma.
HUBER_K = 1.5
#: Ridge weights (relative to the sum of the weights) holding the slope (a
#: little), the curvature (per (10 m)^2) and the cross-track slope at 0.
RIDGE_SLOPE = 1e-9
RIDGE_CURVATURE = 1e-2
RIDGE_CROSS = 1e-2
#: Length scale (m) of the along-track coordinate inside the fit (conditioning).
S_SCALE = 10.0
INV_S_SCALE = 1.0 / S_SCALE
#: A fit steeper than the extractor's slope_max, more curved than this (1/m) or
#: with a depth under the vehicle more than PLAUSIBLE_DEPTH (m) outside the
#: depths of its points is implausible: the memory is cleared.
CURVATURE_MAX = 0.2
PLAUSIBLE_DEPTH = 2.0
#: Allowance (in outlier_sigma) of a fitted point in the envelope (E4).
ENVELOPE_NOISE = 2.0
#: Smallest climb angle (rad) the envelope allows beyond the current path slope.
MIN_CLIMB_LEFT = math.radians(5.0)


class SeabedFit(NamedTuple):
    """One fit of eq (E1) in the frame of the vehicle at ping time."""
    x0: float           #: north of the frame origin (m)
    y0: float           #: east of the frame origin (m)
    cpsi: float         #: cos of the frame heading
    spsi: float         #: sin of the frame heading
    a0: float           #: seabed depth at the origin (m)
    a1: float           #: depth slope along track (1, + = deeper ahead)
    a2: float           #: half the along-track curvature (1/m)
    a3: float           #: depth slope across track (1, + = deeper to starboard)
    s_min: float        #: along-track span of the points used (m)
    s_max: float
    n: int              #: points with weight
    newest_age: float   #: age of the youngest point used (s)

    def depth(self, X: float, Y: float) -> float:
        """Fitted seabed depth (m) at world position (X, Y)."""
        return self.depth_along(X, Y)[0]

    def depth_along(self, X: float, Y: float):
        """``(depth, s)``: the fitted seabed depth (E1, m) at world position
        (X, Y) and its along-track coordinate ``s`` (m) in the fit's frame."""
        dx, dy = X - self.x0, Y - self.y0
        s = dx * self.cpsi + dy * self.spsi
        c = -dx * self.spsi + dy * self.cpsi
        return self.a0 + s * (self.a1 + self.a2 * s) + self.a3 * c, s

    def along(self, X: float, Y: float) -> float:
        return (X - self.x0) * self.cpsi + (Y - self.y0) * self.spsi


def hit_points(d, valid, alpha, x, y, z, theta, psi):
    """World-frame hit points (eq 7 in 3-D) of the valid beams:
    ``[(i, X, Y, Z, phi), ...]`` with ``phi = alpha_i - theta``."""
    cp, sp = math.cos(psi), math.sin(psi)
    out = []
    for i in range(3):
        if valid[i]:
            phi = alpha[i] - theta
            horiz = d[i] * math.cos(phi)
            out.append((i, x + horiz * cp, y + horiz * sp, z + d[i] * math.sin(phi), phi))
    return out


class SeabedEstimator:
    """Memory of accepted hit points and the local seabed fit (module docstring).

    ``params`` is the extractor's parameter set (``fit_*``, ``outlier_*``,
    ``preview_*`` fields of :class:`components.extractor.ExtractorParams`).

    The memory is a table of the stored points in the order they were stored
    (columns ``0 .. _n - 1`` of ``_A``; rows north X, east Y and seabed depth
    Z in m, TF = the ping time T in s for a point the fit uses, ``-inf`` for
    one kept for the envelope only, and T; both ``-inf`` once forgotten). The
    newest :data:`CAPACITY` points count. ``_tmax[k]`` is the latest ping
    time among points ``0..k``, so the points of the last ``fit_memory``
    seconds are one slice found by bisection and a ping works on that slice
    only: a few vectorised operations for the whole slice, Python floats for
    the handful of values that come out of it.
    """

    def __init__(self, params):
        self.p = params
        self._inv_tau = 1.0 / params.fit_age_tau
        self._inv_cross2 = 1.0 / (params.fit_cross * params.fit_cross)
        self._huber = HUBER_K * params.outlier_sigma
        self._base = params.outlier_gate * params.outlier_sigma + params.outlier_margin
        n = 2 * CAPACITY                    # filled up to 2 CAPACITY, then the newest CAPACITY move down
        self._A = np.zeros((5, n))          # stored points: rows X, Y, Z, TF, T
        # work arrays, rewritten every ping: rows s, c (along / across the current
        # heading, m), then Z, TF, T of the slice
        self._P = np.zeros((5, n))
        self._d = np.zeros((2, n))
        self._mask = np.zeros(n, bool)
        self._mask2 = np.zeros(n, bool)
        self._B = np.ones((5, n))           # design matrix columns [1, s/S_SCALE, (s/S_SCALE)^2, c], then Z
        self._coef = np.zeros(4)
        self._xy = np.zeros((2, 1))         # the vehicle's (x, y) and the rotation by -psi of
        self._rot = np.zeros((2, 2))        # one fit, filled in place (no conversion per ping)
        self.reset()

    def reset(self) -> None:
        self._n = 0
        self._tmax = []                    # running maximum of T over the stored points
        self._m = 0                        # points in the last update_fit's slice
        self.fit: Optional[SeabedFit] = None
        self._rejected = [[], [], []]      # per beam: [(ping, X, Y, Z), ...]
        self._ping = 0
        self.rejected_outliers = 0
        self.restarts = 0

    # -- memory ----------------------------------------------------------------
    def _store(self, X: float, Y: float, Z: float, t: float, fit: bool = True) -> None:
        A, n, tmax = self._A, self._n, self._tmax
        if n == A.shape[1]:                # full: keep the newest CAPACITY
            A[:, :CAPACITY] = A[:, n - CAPACITY:]
            del tmax[:n - CAPACITY]
            n = CAPACITY
        A[0, n] = X
        A[1, n] = Y
        A[2, n] = Z
        A[3, n] = t if fit else -math.inf
        A[4, n] = t
        tmax.append(t if not tmax or t > tmax[-1] else tmax[-1])
        self._n = n + 1

    def _first(self, tmin: float) -> int:
        """Column of the first stored point that can be as young as ``tmin``
        (every point before it is older) among the newest CAPACITY."""
        k = bisect.bisect_left(self._tmax, tmin)
        lo = self._n - CAPACITY
        return k if k > lo else lo

    def _forget_near(self, X, Y, Z, b, den, tol):
        """Drop stored points within ``outlier_window`` of (X, Y) that disagree
        with a confirmed new point (the seabed changed there)."""
        fit = self.fit
        w = self.p.outlier_window
        A = self._A[:, max(0, self._n - CAPACITY):self._n]
        dx, dy = A[0] - X, A[1] - Y
        ds = dx * fit.cpsi + dy * fit.spsi
        near = (np.abs(ds) <= w) & (np.abs(dy * fit.cpsi - dx * fit.spsi) <= w)
        bad = near & (np.abs(A[2] - Z - b * ds) / den > tol)
        A[3:5, bad] = -np.inf

    # -- one ping --------------------------------------------------------------
    def gate(self, hits, t: float):
        """Accept or reject each new hit against the last fit (E3); stores the
        accepted ones and returns their beam indices."""
        p = self.p
        base = self._base
        self._ping += 1
        ping = self._ping
        fit = self.fit
        accepted = []
        for i, X, Y, Z, phi in hits:
            if fit is None or p.outlier_gate <= 0.0:
                ok, zp, b, den = True, Z, 0.0, 1.0
            else:
                zp, s = fit.depth_along(X, Y)
                b = fit.a1      # |a1| <= slope_max: a steeper fit is refused
                den = math.sin(phi) - b * math.cos(phi)
                den = den if den > GRAZING else GRAZING
                extra = s - fit.s_max if s > fit.s_max else (fit.s_min - s if s < fit.s_min else 0.0)
                ok = abs(Z - zp) / den <= base + p.outlier_slope * extra
            history = [h for h in self._rejected[i] if ping - h[0] <= CONFIRM_PINGS]
            if not ok:
                agree = 0
                for _, Xc, Yc, Zc in history:
                    dsc = (X - Xc) * fit.cpsi + (Y - Yc) * fit.spsi
                    if abs(Z - Zc - b * dsc) / den <= base:
                        agree += 1
                need = p.outlier_confirm_closer if Z < zp else p.outlier_confirm
                ok = agree >= need
                if ok:
                    self._forget_near(X, Y, Z, b, den, base)
            if ok:
                accepted.append(i)
                self._rejected[i] = []
                self._store(X, Y, Z, t)
            else:
                self.rejected_outliers += 1
                history.append((ping, X, Y, Z))
                self._rejected[i] = history
                if Z < zp:   # closer than the fit: a possible obstacle, kept for the envelope only
                    self._store(X, Y, Z, t, fit=False)
        return accepted

    def update_fit(self, x: float, y: float, psi: float, t: float) -> Optional[SeabedFit]:
        """Fit eq (E1) around the vehicle at (x, y) heading psi at time t;
        ``None`` (and ``self.fit`` unchanged) when too few points support it."""
        p = self.p
        cp, sp = math.cos(psi), math.sin(psi)
        tmin = t - p.fit_memory
        j0, n = self._first(tmin), self._n
        m = self._m = n - j0 if n > j0 else 0
        A, P, mk, mk2 = self._A, self._P[:, :m], self._mask[:m], self._mask2[:m]
        # the slice of the last fit_memory seconds: along / across track of every point
        # (rotate (X - x, Y - y) by -psi), then its Z, TF, T
        xy, rot = self._xy, self._rot
        xy[0, 0], xy[1, 0] = x, y
        rot[0, 0], rot[0, 1], rot[1, 0], rot[1, 1] = cp, sp, -sp, cp
        d = self._d[:, :m]
        np.subtract(A[0:2, j0:n], xy, out=d)
        np.matmul(rot, d, out=P[0:2])
        P[2:5] = A[2:5, j0:n]
        s = P[0]
        # fit points: within the along-track window, used by the fit and young enough
        np.greater_equal(s, -p.fit_behind, out=mk)
        np.less_equal(s, p.fit_ahead, out=mk2)
        mk &= mk2
        np.greater_equal(P[3], tmin, out=mk2)
        mk &= mk2
        idx = mk.nonzero()[0]
        k = idx.size
        if k < MIN_POINTS:
            return None
        F = P[:4].take(idx, axis=1)         # rows s, c, Z, T (= TF) of the fit points
        sj, cj, zj, tj = F[0], F[1], F[2], F[3]
        Bz = self._B[:, :k]
        B = Bz[:4]
        np.multiply(sj, INV_S_SCALE, out=B[1])
        np.multiply(B[1], B[1], out=B[2])
        Bz[3:5] = F[1:3]
        # (E2) weights: age and distance across the track
        e = tj - t
        e *= self._inv_tau
        c2 = cj * cj
        c2 *= self._inv_cross2
        e -= c2
        w = np.exp(e, out=e)
        try:
            Bw = B * w
            a0, a1, a2, a3 = _solve_e1(np.dot(Bw, Bz.T).tolist())
            # one Huber reweighting (scale outlier_sigma) of the residuals; with all
            # of them within HUBER_K outlier_sigma the weights, and the fit, stay
            coef = self._coef
            coef[0], coef[1], coef[2], coef[3] = a0, a1, a2, a3
            res = np.subtract(zj, np.dot(coef, B), out=c2)
            np.abs(res, out=res)
            if res.max() > self._huber:
                np.maximum(res, 1e-12, out=res)
                np.divide(self._huber, res, out=res)
                np.minimum(res, 1.0, out=res)
                w *= res
                np.multiply(B, w, out=Bw)
                a0, a1, a2, a3 = _solve_e1(np.dot(Bw, Bz.T).tolist())
        except np.linalg.LinAlgError:     # the points do not determine the fit (all weights ~0)
            return None
        a1 = a1 / S_SCALE
        a2 = a2 / (S_SCALE * S_SCALE)
        smin, _, zmin, _ = F.min(axis=1).tolist()
        smax, _, zmax, tnew = F.max(axis=1).tolist()
        if abs(a1) > p.slope_max or abs(2.0 * a2) > CURVATURE_MAX \
                or not zmin - PLAUSIBLE_DEPTH <= a0 <= zmax + PLAUSIBLE_DEPTH:
            # the stored points contradict each other (e.g. a host that fed all-zero
            # inputs before the first exchange): start again from this ping's hits
            old = (A[4, :n] < t).nonzero()[0]
            A[3:5, old] = -np.inf
            P[3:5, old[old >= j0] - j0] = -np.inf
            self.fit = None
            self.restarts += 1
            return None
        fit = SeabedFit(x, y, cp, sp, a0, a1, a2, a3, smin, smax, k, t - tnew)
        self.fit = fit
        return fit

    def envelope(self, t: float, u: float, a1: float):
        """Eq (E4) over the stored points ahead, with the along/across-track
        coordinates of the last :meth:`update_fit` (same ping); ``a1`` is
        the fitted depth slope at the vehicle (the path the command follows).

        Returns ``(z_env, fprime)``: the envelope depth (m) and ``f'(s)`` at
        the binding point, so that the envelope's rate is ``v (a1 - f')``
        for an along-track speed ``v``; ``None`` when no stored point lies
        ahead within the horizon."""
        p = self.p
        m = self._m
        P, mk, mk2 = self._P[:, :m], self._mask[:m], self._mask2[:m]
        tmin = t - p.fit_memory
        np.greater(P[0], 0.0, out=mk)
        np.less_equal(P[0], p.preview_horizon, out=mk2)
        mk &= mk2
        np.greater_equal(P[4], tmin, out=mk2)
        mk &= mk2
        idx = mk.nonzero()[0]
        if not idx.size:
            return None
        radius, s_arc, _, tg = self._climb_geometry(u, a1)
        r2 = radius * radius
        cross = p.fit_cross
        noise = ENVELOPE_NOISE * p.outlier_sigma
        sqrt = math.sqrt
        best = math.inf
        sb = None
        for s, c, z, tf in zip(*P[:4].take(idx, axis=1).tolist()):
            if abs(c) > cross:             # further across the track than fit_cross: does not count
                continue
            # f(s) on the arc and on the line; (E4) with the path's slope a1 removed
            q = s if s < s_arc else s_arc
            rise = radius - sqrt(r2 - q * q)
            rise += (s - s_arc if s > s_arc else 0.0) * tg
            v = z - a1 * s
            v += rise
            # a point the fit accepted lies within its noise of the fit: it binds the
            # envelope only when it is more than ENVELOPE_NOISE sigma shallower than
            # the path (a feature the fit cannot follow); an obstacle point binds at once
            if tf >= tmin:
                v += noise
            if v < best:
                best, sb = v, s
        if sb is None:
            return None
        fprime = sb / sqrt(r2 - sb * sb) if sb < s_arc else tg
        return best, fprime

    def _climb_geometry(self, u: float, a1: float):
        """Climb profile f(s) of (E4) relative to the path of depth slope
        ``a1``: a circular arc of radius ``R = 1 / (preview_curvature_gain u)``
        up to the climb that is left before the path slope reaches gamma,
        then a straight line. Returns ``(R, s_arc, f(s_arc), f' beyond)``."""
        p = self.p
        us = u if u > 0.1 else 0.1
        radius = 1.0 / (p.preview_curvature_gain * us)
        g = p.preview_climb_deg * math.pi / 180.0 - math.atan(-a1)
        g = g if g > MIN_CLIMB_LEFT else MIN_CLIMB_LEFT
        return radius, radius * math.sin(g), radius * (1.0 - math.cos(g)), math.tan(g)


def _solve_e1(Mr):
    """Coefficients ``(b0, b1, b2, b3)`` of (E1) in the fit's scaled
    coordinates from the normal equations ``M b = r`` of the weighted least
    squares, given as the rows ``[M_i0, M_i1, M_i2, M_i3, r_i]`` (``M = sum
    w B B^T``, ``r = sum w z B``), with small ridge terms holding ``b2`` and
    ``b3`` at 0 (and ``b1`` a little) when the points do not determine them."""
    M = [row[:4] for row in Mr]
    k = M[0][0] if M[0][0] > 0.0 else 1.0
    M[1][1] += RIDGE_SLOPE * k
    M[2][2] += RIDGE_CURVATURE * k
    M[3][3] += RIDGE_CROSS * k
    return _solve4(M, [row[4] for row in Mr])


def _solve4(M, b):
    """``x`` with ``M x = b`` for a symmetric positive definite 4 x 4 ``M``
    (nested sequences): Gaussian elimination, which needs no pivoting on such a
    matrix, written out; four times cheaper than ``numpy.linalg.solve`` on a
    system this small. Raises ``LinAlgError`` on a non-positive pivot."""
    (a00, a01, a02, a03), (a10, a11, a12, a13), (a20, a21, a22, a23), (a30, a31, a32, a33) = M
    b0, b1, b2, b3 = b
    if a00 <= 0.0:
        raise np.linalg.LinAlgError("normal equations are not positive definite")
    f = a10 / a00; a11 -= f * a01; a12 -= f * a02; a13 -= f * a03; b1 -= f * b0  # noqa: E702
    f = a20 / a00; a21 -= f * a01; a22 -= f * a02; a23 -= f * a03; b2 -= f * b0  # noqa: E702
    f = a30 / a00; a31 -= f * a01; a32 -= f * a02; a33 -= f * a03; b3 -= f * b0  # noqa: E702
    if a11 <= 0.0:
        raise np.linalg.LinAlgError("normal equations are not positive definite")
    f = a21 / a11; a22 -= f * a12; a23 -= f * a13; b2 -= f * b1  # noqa: E702
    f = a31 / a11; a32 -= f * a12; a33 -= f * a13; b3 -= f * b1  # noqa: E702
    if a22 <= 0.0:
        raise np.linalg.LinAlgError("normal equations are not positive definite")
    f = a32 / a22; a33 -= f * a23; b3 -= f * b2  # noqa: E702
    if a33 <= 0.0:
        raise np.linalg.LinAlgError("normal equations are not positive definite")
    x3 = b3 / a33
    x2 = (b2 - a23 * x3) / a22
    x1 = (b1 - a12 * x2 - a13 * x3) / a11
    x0 = (b0 - a01 * x1 - a02 * x2 - a03 * x3) / a00
    return x0, x1, x2, x3
