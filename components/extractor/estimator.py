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

    w_j = exp(-age_j / fit_age_tau) exp(-(c_j / fit_cross)^2) g_j r_j     (E2)

with ``g_j = 1 / max(sin phi_j - a1 cos phi_j, 0.25)^2`` the inverse square
of the hit's range sensitivity (``phi_j = alpha - theta`` of its beam, ``a1``
the last fit's depth slope when it was stored; ``fit_geometry_weight = 0``:
1): a range error moves the hit along its ray and its depth residual by that
factor, so a slanted beam's depth counts more; and ``r_j`` the robust
(Huber) weight of its residual from the first fit times ``g_j`` (one
reweighting; scale ``outlier_sigma``), so that no point moves the fit by
more than a vertical beam's point could. Small ridge terms
hold ``a2`` and ``a3`` at 0 when the points do not determine them (a straight
track has no cross-track spread); with fewer than ``MIN_POINTS_CURVED`` points
that cannot tell the curvature from the slope the fit is a line (D24). A point
old or far across carries little weight, so on a turning track the points
near the path dominate.

A fit steeper than ``slope_max``, curved more than ``CURVATURE_MAX`` or with
a depth under the vehicle outside the depths of its points is implausible
(the stored points contradict each other, e.g. after a host fed all-zero
inputs before its first exchange): the memory is cleared and the fit starts
again from the next hits.

Outliers: a new hit is compared with the last fit (world frame, so it is
valid after the vehicle moved); it is rejected when its *range* residual

    |Z_i - Z_fit(X_i, Y_i)| / den_i > outlier_gate outlier_sigma sqrt(1 + q_i / den_i^2)
                                      + outlier_margin + outlier_slope extrapolation   (E3)

(``den_i = max(sin phi_i - b cos phi_i, 0.25)``, ``phi_i = alpha_i -
theta``, ``b = a1`` the fitted depth slope; ``q_i = B^T M^-1 B`` the fit's
own variance factor at the hit, M the last fit's normal matrix with its
ridge terms and ``B = (1, s / S_SCALE, (s / S_SCALE)^2, c)``: the residual
of a new point against a fitted prediction has the variance sigma^2 (1 +
q); the extrapolation is how far the point lies beyond the fitted span along
track). A rejected return closer than the fit (a possible obstacle) is kept
for the climb envelope (E4), not for the fit, once its geometry across
pings and beams confirms it (E3b, :mod:`components.extractor.obstacle_check`): with
``obstacle_confirm = 2`` the same beam keeps returning short on the next two
pings, or two returns of any beam lie within the gate's threshold plus the
distance travelled of it; a return that a later ray went through (within
``FREE_RAY_RADIUS``, ending beyond it) confirms nothing, nor one whose own ray
went by the new return that way. An accepted return
more than ``ENVELOPE_NOISE`` sigma above the fit enters the fit at once and
the envelope only once confirmed the same way. A multipath spike is one random range of one
ray, which the next ray passes. A rejected return
is accepted after all when ``outlier_confirm``
(closer returns: ``outlier_confirm_closer``) rejected returns among the same
beam's last 4 returns agree with it (a ping without a return of that beam does
not count): a real change of the seabed repeats, a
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
a ping visits only the points of the last ``fit_memory`` seconds (one slice
of the table, found by bisection): the cost of one ping does not grow with
the length of the mission, and nothing is allocated per point.

With ``fit_window = 1`` (an option, off by default) the depth, slope and curvature under the vehicle
that the command uses come from the largest of the nested windows 0.4, 0.6
and 1 times ``-fit_behind .. fit_ahead`` whose confidence intervals still
intersect those of the smaller ones (E1w, :mod:`components.extractor.window`):
a short-wavelength seabed the full window's quadratic cannot follow shrinks
the window, range noise keeps it; the fit's record stays the full window's.
With ``fit_break = 1`` (on in the mission) they come from the fit after a
slope break behind the vehicle where an F test finds one that a cubic term
would not explain (E1k, :mod:`components.extractor.kink`): past a foot, a
crest or a rim the points before it no longer hold the old slope; the climb
envelope (E4) keeps the window's slope as its tangent.

The guidance over the seabed ahead (D22) adds the mirror of (E4) for the
pitch-over, an envelope over the free water the beams prove (E5,
:mod:`components.extractor.guidance`), and the fitted curvature fed forward
in the command rate, ``z_d_rate = v (a1 + 2 a2 v curvature_lead)`` (E6).

This module states the method, its constants and the record of one fit
(:class:`SeabedFit`); the code that runs per ping is
:class:`components.extractor.fit.SeabedEstimator` (compiled when a copy for its
source was built, :mod:`components._compiled`), which the extractor creates.
"""
from __future__ import annotations

import math
from typing import NamedTuple

__all__ = ["SeabedFit", "CAPACITY", "MIN_POINTS", "MIN_POINTS_CURVED", "VIF_MAX", "LINE_RIDGE", "HUBER_K", "RIDGE_SLOPE",
           "RIDGE_CURVATURE", "RIDGE_CROSS", "S_SCALE", "INV_S_SCALE", "CURVATURE_MAX", "PLAUSIBLE_DEPTH",
           "ENVELOPE_NOISE", "MIN_CLIMB_LEFT"]

#: Stored hit points: 3 beams x 120 pings (60 s at 2 Hz). The fit window and
#: fit_memory select far fewer; the ring only bounds memory and work.
CAPACITY = 360
#: Points the fit needs at least (a0, a1 and one more for a check).
MIN_POINTS = 3
#: With fewer points than MIN_POINTS_CURVED (a0, a1, a2 and two residuals
#: that could show one of them is wrong) the fit is a line (a2 held at 0 by
#: the ridge LINE_RIDGE, relative to the sum of the weights) where fitting
#: the curvature would inflate the variance of the slope at the vehicle by
#: more than VIF_MAX (the variance inflation factor; 10 is the usual threshold
#: of serious collinearity): the first three or four hits, two of them 1.5 m
#: apart under the vehicle, one of those 3 sigma long, otherwise bend the fit
#: through their noise and its slope by 20 deg on a flat seabed, which the
#: command rate feeds forward. One ping's three beams (one hit ahead, one
#: under, one behind) tell slope and curvature apart and keep the quadratic,
#: whose depth under the vehicle is the middle beam's.
MIN_POINTS_CURVED = 5
VIF_MAX = 10.0
LINE_RIDGE = 1e6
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
#: depths of its points — plus what the fitted slope and curvature carry over
#: the gap between the points and the vehicle (points all behind it, as at high
#: altitude nose-down) — is implausible: the memory is cleared.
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
        """Fitted seabed depth (E1, m) at world position (X, Y), by the
        expression the outlier gate (E3) evaluates."""
        dx, dy = X - self.x0, Y - self.y0
        s = dx * self.cpsi + dy * self.spsi
        return self.a0 + s * (self.a1 + self.a2 * s) + self.a3 * (-dx * self.spsi + dy * self.cpsi)
