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

The estimator has bounded memory (``CAPACITY`` points in a ring buffer) and
works on preallocated numpy arrays: the cost of one ping does not grow with
the length of the mission.
"""
from __future__ import annotations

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
#: Ridge weights holding curvature (per (10 m)^2) and the cross-track slope at 0.
RIDGE_CURVATURE = 1e-2
RIDGE_CROSS = 1e-2
#: Length scale (m) of the along-track coordinate inside the fit (conditioning).
S_SCALE = 10.0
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
        dx, dy = X - self.x0, Y - self.y0
        s = dx * self.cpsi + dy * self.spsi
        c = -dx * self.spsi + dy * self.cpsi
        return self.a0 + s * (self.a1 + self.a2 * s) + self.a3 * c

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
    """

    def __init__(self, params):
        self.p = params
        self._tan_climb = math.tan(params.preview_climb_deg * math.pi / 180.0)
        n = CAPACITY
        self._XY = np.zeros((2, n))         # stored hit positions: north, east (m)
        # per stored point: s, c (along / across the current heading, m; rewritten
        # every ping), seabed depth Z (m), ping time T (s; -inf = empty or
        # forgotten) and F (1.0: the fit uses the point, 0.0: the envelope only)
        self._W = np.zeros((5, n))
        self._W[3] = -np.inf
        # work arrays (no allocation for the whole buffer per ping)
        self._d = np.zeros((2, n))
        self._mask = np.zeros(n, bool)
        self._mask2 = np.zeros(n, bool)
        self._B = np.ones((4, n))           # design matrix columns [1, s/S_SCALE, (s/S_SCALE)^2, c]
        self._ridge = np.diag([0.0, 1e-9, RIDGE_CURVATURE, RIDGE_CROSS])
        self._xy = np.zeros((2, 1))         # the vehicle's (x, y) and the rotation by -psi of
        self._rot = np.zeros((2, 2))        # one fit, filled in place (no conversion per ping)
        self.reset()

    # rows of the point table (views made on access: a copied or pickled
    # estimator, e.g. an FMU state, must not keep views into the old table)
    @property
    def _Z(self):
        return self._W[2]

    @property
    def _T(self):
        return self._W[3]

    @property
    def _F(self):
        return self._W[4]

    def reset(self) -> None:
        self._T.fill(-np.inf)
        self._i = 0
        self.fit: Optional[SeabedFit] = None
        self._rejected = [[], [], []]      # per beam: [(ping, X, Y, Z), ...]
        self._ping = 0
        self.rejected_outliers = 0
        self.restarts = 0

    # -- memory ----------------------------------------------------------------
    def _store(self, X: float, Y: float, Z: float, t: float, fit: bool = True) -> None:
        i = self._i
        XY, W = self._XY, self._W
        XY[0, i] = X
        XY[1, i] = Y
        W[2, i] = Z                         # rows of W: s, c, Z, T, F
        W[3, i] = t
        W[4, i] = 1.0 if fit else 0.0
        self._i = (i + 1) % CAPACITY

    def _forget_near(self, X, Y, Z, b, den, tol):
        """Drop stored points within ``outlier_window`` of (X, Y) that disagree
        with a confirmed new point (the seabed changed there)."""
        fit = self.fit
        w = self.p.outlier_window
        dx, dy = self._XY[0] - X, self._XY[1] - Y
        ds = dx * fit.cpsi + dy * fit.spsi
        near = (np.abs(ds) <= w) & (np.abs(dy * fit.cpsi - dx * fit.spsi) <= w)
        bad = near & (np.abs(self._Z - Z - b * ds) / den > tol)
        self._T[bad] = -np.inf

    # -- one ping --------------------------------------------------------------
    def gate(self, hits, t: float):
        """Accept or reject each new hit against the last fit (E3); stores the
        accepted ones and returns their beam indices."""
        p = self.p
        base = p.outlier_gate * p.outlier_sigma + p.outlier_margin
        self._ping += 1
        ping = self._ping
        fit = self.fit
        accepted = []
        for i, X, Y, Z, phi in hits:
            if fit is None or p.outlier_gate <= 0.0:
                ok, zp, b, den = True, Z, 0.0, 1.0
            else:
                zp = fit.depth(X, Y)
                b = fit.a1      # |a1| <= slope_max: a steeper fit is refused
                den = math.sin(phi) - b * math.cos(phi)
                den = den if den > GRAZING else GRAZING
                s = fit.along(X, Y)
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
        W, d, m, m2 = self._W, self._d, self._mask, self._mask2
        # along / across track of every stored point: rotate (X - x, Y - y) by -psi
        xy, rot = self._xy, self._rot
        xy[0, 0], xy[1, 0] = x, y
        rot[0, 0], rot[0, 1], rot[1, 0], rot[1, 1] = cp, sp, -sp, cp
        np.subtract(self._XY, xy, out=d)
        np.matmul(rot, d, out=W[0:2])
        s = W[0]
        # window: along-track span, age (an empty slot has T = -inf), fit points only
        np.greater_equal(s, -p.fit_behind, out=m)
        np.less_equal(s, p.fit_ahead, out=m2)
        m &= m2
        np.greater_equal(W[3], t - p.fit_memory, out=m2)
        m &= m2
        np.greater(W[4], 0.5, out=m2)
        m &= m2
        idx = m.nonzero()[0]
        n = idx.size
        if n < MIN_POINTS:
            return None
        sj, cj, zj, tj, _ = W[:, idx]
        B = self._B[:, :n]
        np.multiply(sj, 1.0 / S_SCALE, out=B[1])
        np.multiply(B[1], B[1], out=B[2])
        B[3] = cj
        # (E2) weights: age and distance across the track
        e = (tj - t) * (1.0 / p.fit_age_tau)
        e -= cj * cj * (1.0 / (p.fit_cross * p.fit_cross))
        w0 = np.exp(e, out=e)
        try:
            coef = self._wls(B, zj, w0)
            # one Huber reweighting (scale outlier_sigma) of the residuals
            res = np.abs(zj - np.dot(coef, B))
            np.maximum(res, 1e-12, out=res)
            coef = self._wls(B, zj, w0 * np.minimum(1.0, (HUBER_K * p.outlier_sigma) / res))
        except np.linalg.LinAlgError:     # the points do not determine the fit (all weights ~0)
            return None
        a0 = float(coef[0])
        a1 = float(coef[1]) / S_SCALE
        a2 = float(coef[2]) / (S_SCALE * S_SCALE)
        zmin, zmax = float(zj.min()), float(zj.max())
        if abs(a1) > p.slope_max or abs(2.0 * a2) > CURVATURE_MAX \
                or not zmin - PLAUSIBLE_DEPTH <= a0 <= zmax + PLAUSIBLE_DEPTH:
            # the stored points contradict each other (e.g. a host that fed all-zero
            # inputs before the first exchange): start again from this ping's hits
            self._T[self._T < t] = -np.inf
            self.fit = None
            self.restarts += 1
            return None
        fit = SeabedFit(x, y, cp, sp, a0, a1, a2, float(coef[3]), float(sj.min()), float(sj.max()),
                        n, t - float(tj.max()))
        self.fit = fit
        return fit

    def _wls(self, B, z, w):
        """Weighted least squares of ``z = b B`` (columns ``[1, s, s^2, c]``)
        with small ridge terms holding ``b2``, ``b3`` at 0 (normal equations)."""
        Bw = B * w
        M = Bw @ B.T
        sw = M[0, 0]
        M += self._ridge * (sw if sw > 0.0 else 1.0)
        return _solve4(M.tolist(), (Bw @ z).tolist())

    def envelope(self, t: float, u: float, a1: float):
        """Eq (E4) over the stored points ahead, with the along/across-track
        coordinates of the last :meth:`update_fit` (same ping); ``a1`` is
        the fitted depth slope at the vehicle (the path the command follows).

        Returns ``(z_env, fprime)``: the envelope depth (m) and ``f'(s)`` at
        the binding point, so that the envelope's rate is ``v (a1 - f')``
        for an along-track speed ``v``; ``None`` when no stored point lies
        ahead within the horizon."""
        p = self.p
        W, m, m2 = self._W, self._mask, self._mask2
        np.greater(W[0], 0.0, out=m)
        np.less_equal(W[0], p.preview_horizon, out=m2)
        m &= m2
        np.greater_equal(W[3], t - p.fit_memory, out=m2)
        m &= m2
        idx = m.nonzero()[0]
        if not idx.size:
            return None
        sj, cj, zj, _, fj = W[:, idx]
        radius, s_arc, rise_arc, tg = self._climb_geometry(u, a1)
        # f(s) on the arc and on the line; (E4) with the path's slope a1 removed
        rise = np.minimum(sj, s_arc)
        rise *= rise
        np.subtract(radius * radius, rise, out=rise)
        np.sqrt(rise, out=rise)
        np.subtract(radius, rise, out=rise)
        rise += np.maximum(sj - s_arc, 0.0) * tg
        v = zj - a1 * sj
        v += rise
        # a point the fit accepted lies within its noise of the fit: it binds the
        # envelope only when it is more than ENVELOPE_NOISE sigma shallower than
        # the path (a feature the fit cannot follow); an obstacle point binds at
        # once; points further across the track than fit_cross do not count
        v += fj * (ENVELOPE_NOISE * p.outlier_sigma) + (np.abs(cj) > p.fit_cross) * 1e9
        j = int(v.argmin())
        if v[j] >= 1e8:
            return None
        sb = float(sj[j])
        fprime = sb / math.sqrt(radius * radius - sb * sb) if sb < s_arc else tg
        return float(v[j]), fprime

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


def _solve4(M, b):
    """``x`` with ``M x = b`` for a symmetric positive definite 4 x 4 ``M``
    (nested lists): Gaussian elimination, which needs no pivoting on such a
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
