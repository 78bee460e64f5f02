"""Seabed models: analytic terrains, gridded bathymetry and the beam ray cast.

Frames and signs (SPEC §1): x north, y east, z down (NED), all lengths in
metres. Every model returns the seabed *depth* below the sea surface,
positive down. Terrain *elevation* features (the paper's Gaussians, eq 23)
raise the seabed, so they are subtracted from a base depth.

Sources
-------
``GaussianSeabed``
    ``depth = base_depth − Σ h_n exp(−((x−x_n)² + (y−y_n)²) / (2 σ_n²))``
    (eq 23; the paper's ``Cov`` is σ). :data:`TABLE3` holds the paper's
    Table 3 features, :data:`TABLE3_BASE_DEPTH` the base depth it omits.
``Profile2D``
    An along-track profile (depth depends on x only) for the speed and
    installation-angle studies; segments in :data:`PROFILE2D_SEGMENTS`.
``FlatSeabed``, ``PlaneSeabed``
    Constant depth and an inclined plane (closed-form test cases).
``GridSeabed``
    A regular grid with bilinear interpolation, loaded from ESRI ASCII
    (``.asc``) or NetCDF (``.nc``) files.
``random_gaussian_seabed``
    A seeded random ``GaussianSeabed`` (terrain string ``random7:<seed>``,
    the Monte Carlo study's seabeds): heights, widths and positions drawn
    from :data:`RANDOM_RANGES`, ranges around Table 3's.

:func:`load_seabed` turns the SounderArray's ``terrain`` string into one of
these. The ray/seabed intersection used by the echo sounders is
:meth:`Seabed.ray_intersect`; it lives here because each source can supply
an exact or cheaper method (the grid walks its cells and solves the
quadratic the bilinear patch gives along a ray). See
``docs/seabed_and_sounders.md`` for the algorithm and its guarantees.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Iterable, NamedTuple, Sequence

import numpy as np

__all__ = [
    "SeabedError", "SeabedOutOfBounds", "Seabed", "GaussianFeature",
    "GaussianSeabed", "TABLE3", "TABLE3_BASE_DEPTH", "ProfileSegment",
    "ProfileCorner", "ProfileStep", "Profile2D", "PROFILE2D_LENGTH",
    "PROFILE2D_BASE_DEPTH", "PROFILE2D_SEGMENTS", "PROFILE2D_CORNERS",
    "PROFILE2D_STEPS", "FlatSeabed", "PlaneSeabed", "GridSeabed",
    "save_esri_ascii", "load_seabed", "BUILTIN_SEABEDS", "FLAT_DEPTH",
    "RAY_TOLERANCE", "RandomRanges", "RANDOM_RANGES", "random_gaussian_seabed",
    "parse_random_spec",
]


class SeabedError(ValueError):
    """A seabed cannot be built or loaded (bad file, bad data, bad name)."""


class SeabedOutOfBounds(SeabedError):
    """A point lies outside the horizontal extent of a gridded seabed."""


#: Absolute accuracy (m) to which ray/seabed intersections are refined.
RAY_TOLERANCE = 1e-9
#: Ray-march steps after which every step is at least ``ray_spacing`` long.
_MAX_SAFE_STEPS = 200
#: Length (m) of the ray window a local curvature bound is requested for.
_RAY_WINDOW = 25.0
#: Over-shoot factor of the Newton probe that brackets an approaching hit.
_NEWTON_OVERSHOOT = 1.1
_NEWTON_PAD = 1e-6


# ---------------------------------------------------------------------------
# base class
# ---------------------------------------------------------------------------
class Seabed:
    """Common interface of all seabed models.

    Attributes
    ----------
    name : str
        Short identifier (``"table3"``, a file stem, ...).
    bounds : tuple of float or None
        ``(xmin, xmax, ymin, ymax)`` in metres (x north, y east) for models
        defined on a finite extent, ``None`` for unbounded models.
    max_slope : float
        Upper bound of ``|∇ depth|`` over the whole model (dimensionless,
        tan of the steepest slope). ``inf`` when unknown.
    max_curvature : float
        Upper bound of the spectral norm of the Hessian of ``depth``
        (1/m). ``inf`` when unknown or when the surface has kinks.
    ray_spacing : float
        Longest stretch of a ray (m) the ray cast leaves unchecked when it
        cannot prove a stretch free of the seabed (see :meth:`ray_intersect`).
    """

    name: str = "seabed"
    bounds: tuple[float, float, float, float] | None = None
    max_slope: float = math.inf
    max_curvature: float = math.inf
    ray_spacing: float = 0.1
    #: True when :meth:`curvature_bound` is sharper than ``max_curvature``.
    _local_curvature: bool = False

    # -- queries ------------------------------------------------------------
    def depth(self, x: float, y: float) -> float:
        """Seabed depth at one point.

        Parameters
        ----------
        x, y : float
            North and east position (m, earth frame).

        Returns
        -------
        float
            Depth of the seabed below the surface (m, positive down).
        """
        return self.depth_and_gradient(x, y)[0]

    def depth_array(self, x, y) -> np.ndarray:
        """Vectorised :meth:`depth`; ``x`` and ``y`` broadcast (m)."""
        xb, yb = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        out = np.empty(xb.shape)
        for idx in np.ndindex(xb.shape):
            out[idx] = self.depth(float(xb[idx]), float(yb[idx]))
        return out

    def gradient(self, x: float, y: float) -> tuple[float, float]:
        """Horizontal gradient ``(∂depth/∂x, ∂depth/∂y)`` (dimensionless).

        Positive ``∂depth/∂x`` means the seabed gets deeper towards north.
        """
        _, gx, gy = self.depth_and_gradient(x, y)
        return gx, gy

    def depth_and_gradient(self, x: float, y: float) -> tuple[float, float, float]:
        """``(depth, ∂depth/∂x, ∂depth/∂y)`` at one point, in one evaluation."""
        raise NotImplementedError

    def curvature_bound(self, xa: float, xb: float, ya: float, yb: float) -> float:
        """Upper bound of the Hessian norm of depth over a rectangle (1/m).

        The rectangle is ``[min(xa, xb), max(xa, xb)] × [min(ya, yb),
        max(ya, yb)]``. The default is the global :attr:`max_curvature`.
        """
        return self.max_curvature

    # -- ray cast -----------------------------------------------------------
    def ray_intersect(self, x: float, y: float, z: float,
                      ex: float, ey: float, ez: float, s_max: float,
                      origin: tuple[float, float, float] | None = None
                      ) -> float | None:
        """Distance along a ray to its first intersection with the seabed.

        The ray starts at ``(x, y, z)`` (m, NED) with unit direction
        ``(ex, ey, ez)``. With ``f(s) = z + s·ez − depth(x + s·ex, y + s·ey)``
        (negative above the seabed) the result is the smallest ``s`` in
        ``[0, s_max]`` at which ``f`` changes from negative to ``>= 0``,
        refined to :data:`RAY_TOLERANCE`.

        Parameters
        ----------
        x, y, z : float
            Ray origin (m): north, east, depth.
        ex, ey, ez : float
            Unit direction in the earth frame (ez > 0 points down).
        s_max : float
            Largest distance searched (m).
        origin : tuple of float, optional
            ``depth_and_gradient(x, y)`` if the caller already has it.

        Returns
        -------
        float or None
            Slant distance (m); ``0.0`` if the origin is on or below the
            seabed; ``None`` if the ray meets no seabed within ``s_max``.

        Notes
        -----
        Ray march with provably safe steps, then a bracketed Newton
        refinement. From a point with ``f < 0`` and slope ``g = f'(s)`` a
        step is safe when the bounds cannot reach zero inside it: the
        Lipschitz bound ``f' <= ez + L·c`` (``L`` = :attr:`max_slope`,
        ``c`` the horizontal part of the direction) and the curvature bound
        ``f(s+Δ) <= f + gΔ + ½Mc²Δ²`` (``M`` = :meth:`curvature_bound`). Near
        a transversal hit the curvature step converges quadratically. When
        the safe step is shorter than :attr:`ray_spacing` the march probes
        ahead (a Newton step, over-shot by 10 %, at most ``ray_spacing``),
        so only stretches shorter than ``ray_spacing`` are ever left
        unchecked: a ray can pass through the seabed there only by less
        than ``M·c²·ray_spacing²/8`` (a graze). A sign change gives a
        bracket which safeguarded Newton/bisection refines.
        """
        dg = self.depth_and_gradient
        if origin is None:
            origin = dg(x, y)
        d, gx, gy = origin
        f = z - d
        if f >= 0.0:
            return 0.0
        ch = math.hypot(ex, ey)
        if ch == 0.0:                      # vertical ray: f is linear
            if ez <= 0.0:
                return None
            s = -f / ez
            return s if s <= s_max else None
        lam = ez + self.max_slope * ch     # upper bound of f'(s)
        if not lam > 0.0:                  # f can never increase
            return None
        spacing = self.ray_spacing
        local = self._local_curvature
        m_glob = self.max_curvature
        half_c2 = 0.5 * ch * ch
        s = 0.0
        n_steps = 0
        while True:
            g = ez - (gx * ex + gy * ey)
            if local:
                window = min(s_max - s, _RAY_WINDOW)
                m = self.curvature_bound(x + s * ex, x + (s + window) * ex,
                                         y + s * ey, y + (s + window) * ey)
            else:
                window = math.inf
                m = m_glob
            a = m * half_c2
            step = -f / lam
            if a == 0.0:                   # f exactly linear along the ray
                if g <= 0.0:
                    return None
                step = max(step, -f / g)
            elif a < math.inf:
                disc = math.sqrt(g * g - 4.0 * a * f)
                sc = (-2.0 * f) / (g + disc) if g > 0.0 else (disc - g) / (2.0 * a)
                if sc > step:
                    step = sc
            if step > window:
                step = window              # safe inside the window
            elif step < spacing:
                # the bounds cannot prove a spacing-long stretch free: probe
                if g > 0.0:
                    probe = _NEWTON_OVERSHOOT * (-f / g) + _NEWTON_PAD
                    step = min(spacing, max(step, probe))
                else:
                    step = spacing
            n_steps += 1
            if n_steps > _MAX_SAFE_STEPS and step < spacing:
                step = spacing
            s_new = s + step
            if s_new >= s_max:
                s_new = s_max
            d, gx, gy = dg(x + s_new * ex, y + s_new * ey)
            f_new = z + s_new * ez - d
            if f_new >= 0.0:
                return self._refine(x, y, z, ex, ey, ez, s, f, s_new, f_new)
            if s_new >= s_max:
                return None
            s, f = s_new, f_new

    def _refine(self, x, y, z, ex, ey, ez, a, fa, b, fb) -> float:
        """Root of f in ``[a, b]`` with ``f(a) < 0 <= f(b)``.

        Safeguarded Newton (bisection whenever Newton leaves the bracket),
        started from the regula-falsi point; stops when the bracket is
        narrower than :data:`RAY_TOLERANCE` or the Newton correction is
        below a tenth of it.
        """
        if fb == 0.0:
            return b
        dg = self.depth_and_gradient
        c = a - fa * (b - a) / (fb - fa)
        if not a < c < b:
            c = 0.5 * (a + b)
        for _ in range(200):
            d, gx, gy = dg(x + c * ex, y + c * ey)
            fc = z + c * ez - d
            if fc >= 0.0:
                b = c
                if fc == 0.0:
                    return c
            else:
                a = c
            if b - a <= RAY_TOLERANCE:
                return b
            g = ez - (gx * ex + gy * ey)
            cn = c - fc / g if g > 0.0 else 0.5 * (a + b)
            if not a < cn < b:
                cn = 0.5 * (a + b)
            if abs(cn - c) <= 0.1 * RAY_TOLERANCE:
                return cn
            c = cn
        return b

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r}>"


# ---------------------------------------------------------------------------
# flat and plane
# ---------------------------------------------------------------------------
#: Depth of the built-in ``"flat"`` seabed (m).
FLAT_DEPTH = 100.0


class PlaneSeabed(Seabed):
    """Inclined plane ``depth = depth0 + slope_x·x + slope_y·y``.

    Parameters
    ----------
    depth0 : float
        Depth at the origin (m, positive down).
    slope_x, slope_y : float
        ``∂depth/∂x`` and ``∂depth/∂y`` (dimensionless; positive = deeper
        towards north / east).
    name : str
        Identifier.
    """

    def __init__(self, depth0: float, slope_x: float = 0.0, slope_y: float = 0.0,
                 name: str = "plane"):
        for label, v in (("depth0", depth0), ("slope_x", slope_x),
                         ("slope_y", slope_y)):
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise SeabedError(f"{name}: {label}={v!r} must be a finite number")
        self.depth0 = float(depth0)
        self.slope_x = float(slope_x)
        self.slope_y = float(slope_y)
        self.name = name
        self.max_slope = math.hypot(self.slope_x, self.slope_y)
        self.max_curvature = 0.0

    def depth(self, x: float, y: float) -> float:
        return self.depth0 + self.slope_x * x + self.slope_y * y

    def depth_and_gradient(self, x, y):
        return (self.depth0 + self.slope_x * x + self.slope_y * y,
                self.slope_x, self.slope_y)

    def depth_array(self, x, y) -> np.ndarray:
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        return self.depth0 + self.slope_x * x + self.slope_y * y


class FlatSeabed(PlaneSeabed):
    """Flat seabed at constant ``depth`` (m, positive down)."""

    def __init__(self, depth: float = FLAT_DEPTH, name: str = "flat"):
        super().__init__(depth, 0.0, 0.0, name=name)


# ---------------------------------------------------------------------------
# Gaussian features (paper eq 23, Table 3)
# ---------------------------------------------------------------------------
class GaussianFeature(NamedTuple):
    """One Gaussian elevation feature (paper eq 23).

    ``x`` is north and ``y`` east (m); ``height`` (m) raises the seabed at
    the centre (negative for a depression); ``sigma`` (m) is the paper's
    ``Cov`` in ``exp(−r²/(2σ²))``.
    """

    name: str
    x: float
    y: float
    height: float
    sigma: float


#: The paper's Table 3 (GF1…GF7). The paper's "East" row is our y and its
#: "North" row our x.
TABLE3: tuple[GaussianFeature, ...] = (
    GaussianFeature("GF1", x=0.0, y=-400.0, height=25.0, sigma=120.0),
    GaussianFeature("GF2", x=-400.0, y=0.0, height=18.0, sigma=90.0),
    GaussianFeature("GF3", x=-300.0, y=0.0, height=15.0, sigma=60.0),
    GaussianFeature("GF4", x=0.0, y=0.0, height=26.0, sigma=60.0),
    GaussianFeature("GF5", x=0.0, y=200.0, height=18.0, sigma=35.0),
    GaussianFeature("GF6", x=200.0, y=200.0, height=23.0, sigma=40.0),
    GaussianFeature("GF7", x=200.0, y=400.0, height=21.0, sigma=50.0),
)

#: Base depth of the Table 3 seabed (m). The paper does not state one; 100 m
#: puts the seabed at (−400, −400) at about 99.9 m, so the vehicle starting
#: 40 m above it is at about 60 m depth, well submerged, and the shallowest
#: point of the terrain (near GF4, ≈ 73.5 m) leaves > 70 m of water above.
TABLE3_BASE_DEPTH = 100.0

_INV_SQRT_E = math.exp(-0.5)


class GaussianSeabed(Seabed):
    """Base depth minus a sum of Gaussian elevation features (eq 23).

    ``depth(x, y) = base_depth − Σ h_n exp(−((x−x_n)² + (y−y_n)²)/(2σ_n²))``

    Parameters
    ----------
    base_depth : float
        Depth far from all features (m, positive down).
    features : iterable of GaussianFeature or (x, y, height, sigma)
        Feature centres (m; x north, y east), heights (m, positive raises
        the seabed) and widths σ (m, > 0).
    name : str
        Identifier.

    Notes
    -----
    Bounds used by the ray cast: ``|∇depth| <= Σ |h_n| e^{-1/2} / σ_n``
    (each Gaussian's steepest slope) and ``‖H‖ <= Σ |h_n| / σ_n²`` (each
    Gaussian's largest curvature, at its centre).
    """

    def __init__(self, base_depth: float,
                 features: Iterable[GaussianFeature | Sequence[float]],
                 name: str = "gaussian"):
        if not isinstance(base_depth, (int, float)) or not math.isfinite(base_depth):
            raise SeabedError(f"{name}: base_depth={base_depth!r} must be a finite number")
        feats = []
        for k, feat in enumerate(features):
            if isinstance(feat, GaussianFeature):
                f = feat
            else:
                vals = tuple(feat)
                if len(vals) != 4:
                    raise SeabedError(f"{name}: feature {k} must be (x, y, height, "
                                      f"sigma), got {feat!r}")
                f = GaussianFeature(f"G{k + 1}", *(float(v) for v in vals))
            for label in ("x", "y", "height", "sigma"):
                v = getattr(f, label)
                if not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise SeabedError(f"{name}: feature {f.name} {label}={v!r} "
                                      "must be a finite number")
            if f.sigma <= 0.0:
                raise SeabedError(f"{name}: feature {f.name} sigma={f.sigma!r} must be > 0")
            feats.append(f)
        self.name = name
        self.base_depth = float(base_depth)
        self.features: tuple[GaussianFeature, ...] = tuple(feats)
        # (x_n, y_n, h_n, -1/(2σ²), 1/σ²) for the scalar loops
        self._terms = tuple((float(f.x), float(f.y), float(f.height),
                             -0.5 / f.sigma ** 2, 1.0 / f.sigma ** 2) for f in feats)
        self._xn = np.array([f.x for f in feats], float)
        self._yn = np.array([f.y for f in feats], float)
        self._hn = np.array([f.height for f in feats], float)
        self._kn = np.array([-0.5 / f.sigma ** 2 for f in feats], float)
        self.max_slope = sum(abs(f.height) * _INV_SQRT_E / f.sigma for f in feats)
        self.max_curvature = sum(abs(f.height) / f.sigma ** 2 for f in feats)

    def depth(self, x: float, y: float) -> float:
        d = self.base_depth
        exp = math.exp
        for xn, yn, h, k, _ in self._terms:
            dx = x - xn
            dy = y - yn
            d -= h * exp((dx * dx + dy * dy) * k)
        return d

    def depth_and_gradient(self, x: float, y: float):
        d = self.base_depth
        gx = 0.0
        gy = 0.0
        exp = math.exp
        for xn, yn, h, k, q in self._terms:
            dx = x - xn
            dy = y - yn
            t = h * exp((dx * dx + dy * dy) * k)
            d -= t
            t *= q
            gx += t * dx
            gy += t * dy
        return d, gx, gy

    def depth_array(self, x, y) -> np.ndarray:
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        out = np.full(np.broadcast_shapes(x.shape, y.shape), self.base_depth)
        for xn, yn, h, k, _ in self._terms:
            dx = x - xn
            dy = y - yn
            out -= h * np.exp((dx * dx + dy * dy) * k)
        return out


# ---------------------------------------------------------------------------
# 2-D along-track profile
# ---------------------------------------------------------------------------
class ProfileSegment(NamedTuple):
    """One documented stretch of the along-track profile (x north, m)."""

    x_start: float
    x_end: float
    kind: str
    description: str


class ProfileCorner(NamedTuple):
    """A smoothed change of the along-track slope.

    At ``x`` (m) the slope ``∂depth/∂x`` changes by ``slope_change``
    (positive = the seabed starts falling away more steeply), spread over
    a softplus of half-width ``width`` (m).
    """

    x: float
    slope_change: float
    width: float


class ProfileStep(NamedTuple):
    """A tanh-smoothed rise of the seabed by ``rise`` (m) centred at ``x``.

    ``depth −= rise/2 · (1 + tanh((x − x_s)/width))``: 76 % of the rise
    lies within ``|x − x_s| < width``, 10–90 % over ``2.197·width``.
    """

    x: float
    rise: float
    width: float


#: Depth of the flat parts of the profile before the final step (m).
PROFILE2D_BASE_DEPTH = 100.0
#: Length of the designed profile (m); the vehicle runs north from x = 0.
PROFILE2D_LENGTH = 1200.0

_GENTLE_SLOPE = math.tan(math.radians(3.0))
_RIDGE_SLOPE = math.tan(math.radians(22.0))
_RIDGE_HEIGHT = 20.0
_RIDGE_FLANK = _RIDGE_HEIGHT / _RIDGE_SLOPE          # 49.50 m
_RIDGE_TOP = 20.0
_CANYON_SLOPE = math.tan(math.radians(20.0))
_CANYON_DEPTH = 15.0
_CANYON_FLANK = _CANYON_DEPTH / _CANYON_SLOPE        # 41.21 m
_STEP_RISE = 6.0
_STEP_WIDTH = 1.5

_X_GENTLE = 150.0
_X_RIDGE = 520.0
_X_RIDGE_END = _X_RIDGE + 2 * _RIDGE_FLANK + _RIDGE_TOP
_X_CANYON = 720.0
_X_CANYON_END = _X_CANYON + 2 * _CANYON_FLANK
_X_STEP = 950.0

#: Slope corners of the design (x, slope change, smoothing half-width).
PROFILE2D_CORNERS: tuple[ProfileCorner, ...] = (
    ProfileCorner(_X_GENTLE, -_GENTLE_SLOPE, 10.0),
    ProfileCorner(_X_GENTLE + 150.0, 2 * _GENTLE_SLOPE, 10.0),
    ProfileCorner(_X_GENTLE + 300.0, -_GENTLE_SLOPE, 10.0),
    ProfileCorner(_X_RIDGE, -_RIDGE_SLOPE, 4.0),
    ProfileCorner(_X_RIDGE + _RIDGE_FLANK, _RIDGE_SLOPE, 4.0),
    ProfileCorner(_X_RIDGE + _RIDGE_FLANK + _RIDGE_TOP, _RIDGE_SLOPE, 4.0),
    ProfileCorner(_X_RIDGE_END, -_RIDGE_SLOPE, 4.0),
    ProfileCorner(_X_CANYON, _CANYON_SLOPE, 3.0),
    ProfileCorner(_X_CANYON + _CANYON_FLANK, -2 * _CANYON_SLOPE, 3.0),
    ProfileCorner(_X_CANYON_END, _CANYON_SLOPE, 3.0),
)

#: Steps of the design (centre, rise, tanh half-width).
PROFILE2D_STEPS: tuple[ProfileStep, ...] = (
    ProfileStep(_X_STEP, _STEP_RISE, _STEP_WIDTH),
)

#: The documented segments (nominal, before smoothing of the corners).
PROFILE2D_SEGMENTS: tuple[ProfileSegment, ...] = (
    ProfileSegment(0.0, _X_GENTLE, "flat",
                   "flat start at 100 m so the vehicle settles"),
    ProfileSegment(_X_GENTLE, _X_GENTLE + 150.0, "gentle_up",
                   "3° rise over 150 m (to 92.5 m after smoothing)"),
    ProfileSegment(_X_GENTLE + 150.0, _X_GENTLE + 300.0, "gentle_down",
                   "3° fall over 150 m back to 100 m"),
    ProfileSegment(_X_GENTLE + 300.0, _X_RIDGE, "flat", "flat at 100 m"),
    ProfileSegment(_X_RIDGE, _X_RIDGE_END, "ridge",
                   "20 m ridge, 22° flanks of 49.5 m, 20 m flat top"),
    ProfileSegment(_X_RIDGE_END, _X_CANYON, "flat", "flat at 100 m"),
    ProfileSegment(_X_CANYON, _X_CANYON_END, "canyon",
                   "V-canyon 15 m deep (14.2 m after smoothing), 20° flanks"),
    ProfileSegment(_X_CANYON_END, _X_STEP - 4 * _STEP_WIDTH, "flat",
                   "flat at 100 m"),
    ProfileSegment(_X_STEP - 4 * _STEP_WIDTH, _X_STEP + 4 * _STEP_WIDTH, "step",
                   "6 m rise, tanh half-width 1.5 m (63° at its steepest)"),
    ProfileSegment(_X_STEP + 4 * _STEP_WIDTH, PROFILE2D_LENGTH, "flat",
                   "flat end at 94 m"),
)


def _softplus(t: float) -> float:
    """``log(1 + e^t)`` without overflow."""
    if t > 36.0:
        return t
    if t < -36.0:
        return math.exp(t)
    if t > 0.0:
        return t + math.log1p(math.exp(-t))
    return math.log1p(math.exp(t))


class Profile2D(Seabed):
    """Along-track profile: depth depends on x (north) only, y is ignored.

    ``depth(x) = base_depth + Σ_j (Δk_j w_j / 2) softplus(2(x − x_j)/w_j)
    − Σ_s (r_s / 2)(1 + tanh((x − x_s)/w_s))``

    Each corner term is a slope change ``Δk_j`` smoothed over ``w_j`` (its
    derivative is ``Δk_j · logistic(2(x − x_j)/w_j)``), so the depth is
    piecewise linear between corners up to smoothing, and depth, slope and
    curvature are analytic and continuous everywhere. Before the first
    corner the depth is exactly ``base_depth``; beyond the designed length
    it stays at its final value.

    Parameters
    ----------
    base_depth : float
        Depth of the flat start (m, positive down).
    corners : sequence of ProfileCorner
        Slope changes; default :data:`PROFILE2D_CORNERS`.
    steps : sequence of ProfileStep
        tanh steps; default :data:`PROFILE2D_STEPS`.
    segments : sequence of ProfileSegment
        Documentation table for plots; default :data:`PROFILE2D_SEGMENTS`.
    name : str
        Identifier.
    """

    _local_curvature = True
    _BIN = 1.0           # width (m) of the curvature-bound bins

    def __init__(self, base_depth: float = PROFILE2D_BASE_DEPTH,
                 corners: Sequence[ProfileCorner] = PROFILE2D_CORNERS,
                 steps: Sequence[ProfileStep] = PROFILE2D_STEPS,
                 segments: Sequence[ProfileSegment] = PROFILE2D_SEGMENTS,
                 name: str = "profile2d"):
        if not isinstance(base_depth, (int, float)) or not math.isfinite(base_depth):
            raise SeabedError(f"{name}: base_depth={base_depth!r} must be a finite number")
        self.name = name
        self.base_depth = float(base_depth)
        self.corners = tuple(ProfileCorner(*map(float, c)) for c in corners)
        self.steps = tuple(ProfileStep(*map(float, s)) for s in steps)
        self.segments = tuple(segments)
        for c in self.corners:
            if not c.width > 0.0:
                raise SeabedError(f"{name}: corner at x={c.x} needs width > 0")
        for st in self.steps:
            if not st.width > 0.0:
                raise SeabedError(f"{name}: step at x={st.x} needs width > 0")
        # scalar-loop tuples: (x_j, 2/w_j, Δk_j w_j/2, Δk_j)
        self._c = tuple((c.x, 2.0 / c.width, 0.5 * c.slope_change * c.width,
                         c.slope_change) for c in self.corners)
        # (x_s, 1/w_s, r_s/2, r_s/(2 w_s))
        self._s = tuple((s.x, 1.0 / s.width, 0.5 * s.rise, 0.5 * s.rise / s.width)
                        for s in self.steps)
        self._build_bounds()

    # -- evaluation ---------------------------------------------------------
    def depth(self, x: float, y: float = 0.0) -> float:
        d = self.base_depth
        for xj, inv, amp, _ in self._c:
            d += amp * _softplus((x - xj) * inv)
        for xs, inv, half, _ in self._s:
            d -= half * (1.0 + math.tanh((x - xs) * inv))
        return d

    def depth_and_gradient(self, x: float, y: float = 0.0):
        d = self.base_depth
        g = 0.0
        exp = math.exp
        for xj, inv, amp, dk in self._c:
            t = (x - xj) * inv
            if t > 36.0:
                d += amp * t
                g += dk
            elif t < -36.0:
                d += amp * exp(t)
            else:
                e = exp(-abs(t))
                if t > 0.0:
                    d += amp * (t + math.log1p(e))
                    g += dk / (1.0 + e)
                else:
                    d += amp * math.log1p(e)
                    g += dk * e / (1.0 + e)
        for xs, inv, half, slope in self._s:
            th = math.tanh((x - xs) * inv)
            d -= half * (1.0 + th)
            g -= slope * (1.0 - th * th)
        return d, g, 0.0

    def depth_array(self, x, y=0.0) -> np.ndarray:
        x = np.asarray(x, float)
        shape = np.broadcast_shapes(x.shape, np.shape(y))
        out = np.full(x.shape, self.base_depth)
        for xj, inv, amp, _ in self._c:
            out += amp * np.logaddexp(0.0, (x - xj) * inv)
        for xs, inv, half, _ in self._s:
            out -= half * (1.0 + np.tanh((x - xs) * inv))
        return np.broadcast_to(out, shape).copy()

    def curvature(self, x) -> np.ndarray:
        """``∂²depth/∂x²`` (1/m) at the points ``x`` (m)."""
        x = np.asarray(x, float)
        out = np.zeros(x.shape)
        for xj, inv, _, dk in self._c:
            sg = 0.5 * (1.0 + np.tanh(0.5 * (x - xj) * inv))   # logistic(t)
            out += dk * inv * sg * (1.0 - sg)
        for xs, inv, half, _ in self._s:
            th = np.tanh((x - xs) * inv)
            out += 2.0 * half * inv * inv * th * (1.0 - th * th)
        return out

    # -- bounds for the ray cast -------------------------------------------
    def _build_bounds(self) -> None:
        """Rigorous slope and curvature bounds, the latter binned along x.

        For every bin the bound is the sum over terms of each term's
        maximum |second derivative| over the bin, evaluated in closed form
        (each term's |f''| is unimodal in the distance from its centre, the
        tanh term's peaks at |u| = atanh(1/√3)).
        """
        xs_all = [c.x for c in self.corners] + [s.x for s in self.steps]
        wmax = max([c.width for c in self.corners] + [s.width for s in self.steps]
                   + [1.0])
        if xs_all:
            lo = math.floor(min(xs_all) - 40.0 * wmax)
            hi = math.ceil(max(xs_all) + 40.0 * wmax)
        else:
            lo, hi = -1.0, 1.0
        nb = int(math.ceil((hi - lo) / self._BIN))
        a = lo + self._BIN * np.arange(nb)
        b = a + self._BIN
        bound = np.zeros(nb)
        for xj, inv, _, dk in self._c:
            xc = np.clip(xj, a, b)                      # closest point to centre
            t = (xc - xj) * inv
            sg = 0.5 * (1.0 + np.tanh(0.5 * t))
            bound += abs(dk) * inv * sg * (1.0 - sg)
        u_pk = math.atanh(1.0 / math.sqrt(3.0))
        for xs, inv, half, _ in self._s:
            cand = [a, b]
            for pk in (xs - u_pk / inv, xs + u_pk / inv):
                cand.append(np.clip(pk, a, b))
            best = np.zeros(nb)
            for xc in cand:
                th = np.tanh((xc - xs) * inv)
                best = np.maximum(best, np.abs(2.0 * half * inv * inv * th * (1.0 - th * th)))
            bound += best
        # 1e-12 relative pad for the rounding of the bound itself
        self._bins = (bound * (1.0 + 1e-12) + 1e-15).tolist()
        self._bin_lo = lo
        self._nbins = nb
        self.max_curvature = float(max(self._bins))
        # slope bound: |depth'| on a fine grid plus curvature · half-spacing
        h = 0.05
        xg = np.arange(lo, hi + h, h)
        slope = np.zeros_like(xg)
        for xj, inv, _, dk in self._c:
            slope += dk * 0.5 * (1.0 + np.tanh(0.5 * (xg - xj) * inv))
        for xs, inv, half, _ in self._s:
            th = np.tanh((xg - xs) * inv)
            slope -= half * inv * (1.0 - th * th)
        self.max_slope = float(np.max(np.abs(slope)) + self.max_curvature * h / 2)

    def curvature_bound(self, xa, xb, ya=0.0, yb=0.0) -> float:
        if xa > xb:
            xa, xb = xb, xa
        i0 = int(math.floor((xa - self._bin_lo) / self._BIN))
        i1 = int(math.floor((xb - self._bin_lo) / self._BIN))
        n = self._nbins
        i0 = 0 if i0 < 0 else (n - 1 if i0 >= n else i0)
        i1 = 0 if i1 < 0 else (n - 1 if i1 >= n else i1)
        if i0 == i1:
            return self._bins[i0]
        return max(self._bins[i0:i1 + 1])

    def segment_at(self, x: float) -> ProfileSegment | None:
        """The documented segment containing ``x`` (m), or ``None``."""
        for seg in self.segments:
            if seg.x_start <= x < seg.x_end:
                return seg
        if self.segments and x == self.segments[-1].x_end:
            return self.segments[-1]
        return None


# ---------------------------------------------------------------------------
# regular grid
# ---------------------------------------------------------------------------
_AXIS_RTOL = 1e-6


def _check_axis(values, label: str, source: str) -> tuple[np.ndarray, bool]:
    """Validate a grid axis; returns (increasing axis, flipped?)."""
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise SeabedError(f"{source}: {label} axis is not numeric ({exc})") from None
    if a.ndim != 1:
        raise SeabedError(f"{source}: {label} axis must be 1-D, has shape {a.shape}")
    if a.size < 2:
        raise SeabedError(f"{source}: {label} axis needs at least 2 points, has {a.size}")
    if not np.all(np.isfinite(a)):
        raise SeabedError(f"{source}: {label} axis contains NaN or infinite values")
    diff = np.diff(a)
    flipped = False
    if np.all(diff < 0):
        a = a[::-1].copy()
        diff = -diff[::-1]
        flipped = True
    elif not np.all(diff > 0):
        k = int(np.argmax(diff <= 0)) if np.any(diff > 0) else 0
        raise SeabedError(f"{source}: {label} axis is not strictly monotonic "
                          f"(at index {k}: {a[k]!r} -> {a[k + 1]!r})")
    h = (a[-1] - a[0]) / (a.size - 1)
    dev = float(np.max(np.abs(diff - h)))
    if dev > _AXIS_RTOL * h:
        raise SeabedError(f"{source}: {label} axis is not regularly spaced "
                          f"(spacing {h:g} m, deviation up to {dev:g} m)")
    return a, flipped


class GridSeabed(Seabed):
    """Depth on a regular grid, bilinear between the nodes.

    Parameters
    ----------
    x : array_like, shape (nx,)
        North coordinates of the nodes (m), strictly monotonic and regular
        (a decreasing axis is flipped together with the data).
    y : array_like, shape (ny,)
        East coordinates of the nodes (m), likewise.
    depth : array_like, shape (nx, ny)
        ``depth[i, j]`` is the depth (m, positive down) at ``(x[i], y[j])``.
    name : str
        Identifier.
    source : str
        Where the data came from (file name), used in error messages.

    Raises
    ------
    SeabedError
        Axes not 1-D, not strictly monotonic, not regular, fewer than 2
        nodes, shape mismatch, or NaN / infinite depths.

    Notes
    -----
    The extent is node-to-node: ``bounds = (x[0], x[-1], y[0], y[-1])``.
    Queries outside raise :class:`SeabedOutOfBounds`. The gradient is that
    of the bilinear patch containing the point (on a cell edge, the cell
    with the larger index unless the point lies on the last node line);
    it is discontinuous across cell edges.
    """

    def __init__(self, x, y, depth, name: str = "grid", source: str = "<array>"):
        xa, fx = _check_axis(x, "x (north)", source)
        ya, fy = _check_axis(y, "y (east)", source)
        try:
            d = np.array(depth, dtype=float)
        except (TypeError, ValueError) as exc:
            raise SeabedError(f"{source}: depth values are not numeric ({exc})") from None
        if d.shape != (xa.size, ya.size):
            raise SeabedError(f"{source}: depth has shape {d.shape}, expected "
                              f"{(xa.size, ya.size)} = (len(x), len(y))")
        bad = int(np.count_nonzero(~np.isfinite(d)))
        if bad:
            raise SeabedError(f"{source}: {bad} of {d.size} depth cells are NaN, "
                              "NODATA or infinite")
        if fx:
            d = d[::-1, :]
        if fy:
            d = d[:, ::-1]
        self.name = name
        self.source = source
        self.x = xa
        self.y = ya
        self.depth_grid = np.ascontiguousarray(d)
        self.depth_grid.setflags(write=False)
        self._setup()

    def _setup(self) -> None:
        xa, ya, d = self.x, self.y, self.depth_grid
        self.nx, self.ny = d.shape
        self.dx = float((xa[-1] - xa[0]) / (self.nx - 1))
        self.dy = float((ya[-1] - ya[0]) / (self.ny - 1))
        self._x0 = float(xa[0])
        self._y0 = float(ya[0])
        self._fxmax = float(self.nx - 1)
        self._fymax = float(self.ny - 1)
        self.bounds = (float(xa[0]), float(xa[-1]), float(ya[0]), float(ya[-1]))
        self._mv = memoryview(np.ascontiguousarray(d).ravel())
        # |∇| of a bilinear patch is the norm of an affine map: largest at a corner
        gx = np.diff(d, axis=0) / self.dx        # (nx-1, ny)
        gy = np.diff(d, axis=1) / self.dy        # (nx, ny-1)
        corner = np.maximum.reduce([
            np.hypot(gx[:, :-1], gy[:-1, :]), np.hypot(gx[:, 1:], gy[:-1, :]),
            np.hypot(gx[:, :-1], gy[1:, :]), np.hypot(gx[:, 1:], gy[1:, :])])
        self.max_slope = float(corner.max()) * (1.0 + 1e-12)
        self.max_curvature = math.inf          # kinks across cell edges

    def __reduce__(self):
        return (type(self), (self.x, self.y, self.depth_grid, self.name, self.source))

    # -- evaluation ---------------------------------------------------------
    def _out_of_bounds(self, x, y) -> SeabedOutOfBounds:
        x0, x1, y0, y1 = self.bounds
        return SeabedOutOfBounds(
            f"point (x={x!r}, y={y!r}) m is outside the grid {self.name!r} "
            f"(x north {x0:g}..{x1:g} m, y east {y0:g}..{y1:g} m)")

    def _cell(self, x: float, y: float):
        fx = (x - self._x0) / self.dx
        fy = (y - self._y0) / self.dy
        if not (-1e-9 <= fx <= self._fxmax + 1e-9 and -1e-9 <= fy <= self._fymax + 1e-9):
            raise self._out_of_bounds(x, y)
        i = int(fx) if fx > 0.0 else 0
        j = int(fy) if fy > 0.0 else 0
        if i > self.nx - 2:
            i = self.nx - 2
        if j > self.ny - 2:
            j = self.ny - 2
        return i, j, fx - i, fy - j

    def depth(self, x: float, y: float) -> float:
        i, j, tx, ty = self._cell(x, y)
        mv = self._mv
        k = i * self.ny + j
        d00 = mv[k]
        d01 = mv[k + 1]
        d10 = mv[k + self.ny]
        d11 = mv[k + self.ny + 1]
        return d00 + tx * (d10 - d00) + ty * (d01 - d00) + tx * ty * (d00 - d01 - d10 + d11)

    def depth_and_gradient(self, x: float, y: float):
        i, j, tx, ty = self._cell(x, y)
        mv = self._mv
        k = i * self.ny + j
        d00 = mv[k]
        d01 = mv[k + 1]
        d10 = mv[k + self.ny]
        d11 = mv[k + self.ny + 1]
        c11 = d00 - d01 - d10 + d11
        c10 = d10 - d00
        c01 = d01 - d00
        return (d00 + tx * c10 + ty * c01 + tx * ty * c11,
                (c10 + ty * c11) / self.dx, (c01 + tx * c11) / self.dy)

    def depth_array(self, x, y) -> np.ndarray:
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        fx = (x - self._x0) / self.dx
        fy = (y - self._y0) / self.dy
        ok = ((fx >= -1e-9) & (fx <= self._fxmax + 1e-9)
              & (fy >= -1e-9) & (fy <= self._fymax + 1e-9))
        if not np.all(ok):
            k = np.argmin(ok.ravel())
            raise self._out_of_bounds(float(x.ravel()[k]), float(y.ravel()[k]))
        i = np.clip(np.floor(fx).astype(np.intp), 0, self.nx - 2)
        j = np.clip(np.floor(fy).astype(np.intp), 0, self.ny - 2)
        tx = fx - i
        ty = fy - j
        d = self.depth_grid
        d00 = d[i, j]
        d01 = d[i, j + 1]
        d10 = d[i + 1, j]
        d11 = d[i + 1, j + 1]
        return d00 + tx * (d10 - d00) + ty * (d01 - d00) + tx * ty * (d00 - d01 - d10 + d11)

    # -- ray cast: Lipschitz skip, then exact walk through the cells -------
    def ray_intersect(self, x, y, z, ex, ey, ez, s_max, origin=None):
        """First intersection, exact for the bilinear surface.

        Like :meth:`Seabed.ray_intersect`, but the search stops where the
        ray leaves the grid (``None``: no return). Far from the seabed the
        ray advances by Lipschitz-safe steps ``−f/(ez + L·c)``; within a
        cell of the surface it walks cell by cell, and in each cell solves
        the quadratic that the bilinear patch gives along the ray, so no
        intersection can be missed.
        """
        d = origin[0] if origin is not None else self.depth(x, y)
        f = z - d
        if f >= 0.0:
            return 0.0
        ch = math.hypot(ex, ey)
        if ch == 0.0:
            if ez <= 0.0:
                return None
            s = -f / ez
            return s if s <= s_max else None
        x0, x1, y0, y1 = self.bounds
        s_lim = s_max
        if ex > 0.0:
            s_lim = min(s_lim, (x1 - x) / ex)
        elif ex < 0.0:
            s_lim = min(s_lim, (x0 - x) / ex)
        if ey > 0.0:
            s_lim = min(s_lim, (y1 - y) / ey)
        elif ey < 0.0:
            s_lim = min(s_lim, (y0 - y) / ey)
        lam = ez + self.max_slope * ch
        if not lam > 0.0:
            return None
        cell = min(self.dx, self.dy)
        s = 0.0
        while True:
            step = -f / lam
            if step < cell:
                break
            s_new = s + step
            if s_new >= s_lim:
                return None
            f_new = z + s_new * ez - self.depth(x + s_new * ex, y + s_new * ey)
            if f_new >= 0.0:         # only by rounding: walk from s
                break
            s, f = s_new, f_new
        return self._walk(x, y, z, ex, ey, ez, s, s_lim)

    def _walk(self, x, y, z, ex, ey, ez, s, s_lim):
        X0, Y0, hx, hy = self._x0, self._y0, self.dx, self.dy
        nx, ny, mv = self.nx, self.ny, self._mv
        fx = (x + s * ex - X0) / hx
        fy = (y + s * ey - Y0) / hy
        i = math.ceil(fx) - 1 if ex < 0.0 else math.floor(fx)
        j = math.ceil(fy) - 1 if ey < 0.0 else math.floor(fy)
        i = min(max(i, 0), nx - 2)
        j = min(max(j, 0), ny - 2)
        di = 1 if ex > 0.0 else -1
        dj = 1 if ey > 0.0 else -1
        ax = ex / hx
        ay = ey / hy
        inf = math.inf
        while True:
            if ex > 0.0:
                tx = (X0 + (i + 1) * hx - x) / ex
            elif ex < 0.0:
                tx = (X0 + i * hx - x) / ex
            else:
                tx = inf
            if ey > 0.0:
                ty = (Y0 + (j + 1) * hy - y) / ey
            elif ey < 0.0:
                ty = (Y0 + j * hy - y) / ey
            else:
                ty = inf
            s_out = min(tx, ty, s_lim)
            length = s_out - s if s_out > s else 0.0
            k = i * ny + j
            d00 = mv[k]
            d01 = mv[k + 1]
            d10 = mv[k + ny]
            d11 = mv[k + ny + 1]
            c10 = d10 - d00
            c01 = d01 - d00
            c11 = d00 - d01 - d10 + d11
            X = (x + s * ex - X0) / hx - i
            Y = (y + s * ey - Y0) / hy - j
            C = z + s * ez - (d00 + c10 * X + c01 * Y + c11 * X * Y)
            B = ez - (c10 * ax + c01 * ay + c11 * (X * ay + Y * ax))
            A = -c11 * ax * ay
            r = _first_root(A, B, C, length)
            if r is not None:
                return s + r
            if s_out >= s_lim:
                return None
            if tx <= ty:
                i += di
            if ty <= tx:
                j += dj
            if not (0 <= i <= nx - 2 and 0 <= j <= ny - 2):
                return None
            s = s_out

    # -- file formats ------------------------------------------------------
    @classmethod
    def from_esri_ascii(cls, path, values: str = "elevation") -> "GridSeabed":
        """Load an ESRI ASCII grid (``.asc``).

        Parameters
        ----------
        path : str or path-like
            File name.
        values : {"elevation", "depth"}
            ``"elevation"`` (default, the usual convention of the format):
            values are heights, positive up, and ``depth = −value``.
            ``"depth"``: values are depths, positive down.

        Notes
        -----
        Header keys (case-insensitive): ``ncols``, ``nrows``, ``xllcorner``
        or ``xllcenter``, ``yllcorner`` or ``yllcenter``, ``cellsize`` (or
        ``dx`` and ``dy``), optional ``NODATA_value``. The format's x is
        easting and its y northing: they become our y (east) and x (north).
        Rows run north to south. Values are taken at cell centres (the
        nodes of the bilinear grid), so the usable extent is centre to
        centre, half a cell inside the corner extent. Any NODATA cell is an
        error.
        """
        if values not in ("elevation", "depth"):
            raise SeabedError(f"{path}: values={values!r} must be 'elevation' or 'depth'")
        text = _read_text(path, "ESRI ASCII grid")
        lines = text.splitlines()
        header: dict[str, str] = {}
        n = 0
        for n, line in enumerate(lines):
            parts = line.split()
            if not parts:
                continue
            if _is_number(parts[0]):
                break
            if len(parts) != 2:
                raise SeabedError(f"{path}: malformed ESRI ASCII header line {n + 1}: {line!r}")
            header[parts[0].lower()] = parts[1]
        else:
            n = len(lines)

        def num(key, conv=float):
            if key not in header:
                raise SeabedError(f"{path}: ESRI ASCII header lacks '{key}'")
            try:
                return conv(header[key])
            except ValueError:
                raise SeabedError(f"{path}: ESRI ASCII header {key}={header[key]!r} "
                                  "is not a number") from None

        ncols = num("ncols", int)
        nrows = num("nrows", int)
        if "cellsize" in header:
            dxe = dyn = num("cellsize")
        elif "dx" in header and "dy" in header:
            dxe, dyn = num("dx"), num("dy")
        else:
            raise SeabedError(f"{path}: ESRI ASCII header lacks 'cellsize'")
        if not (dxe > 0 and dyn > 0):
            raise SeabedError(f"{path}: ESRI ASCII cell size must be > 0")
        if "xllcenter" in header:
            e0 = num("xllcenter")
        else:
            e0 = num("xllcorner") + 0.5 * dxe
        if "yllcenter" in header:
            n0 = num("yllcenter")
        else:
            n0 = num("yllcorner") + 0.5 * dyn
        nodata = num("nodata_value") if "nodata_value" in header else None
        try:
            data = np.array(" ".join(lines[n:]).split(), dtype=float)
        except ValueError as exc:
            raise SeabedError(f"{path}: ESRI ASCII data is not numeric ({exc})") from None
        if data.size != nrows * ncols:
            raise SeabedError(f"{path}: ESRI ASCII grid declares {nrows} x {ncols} = "
                              f"{nrows * ncols} values but holds {data.size}")
        grid = data.reshape(nrows, ncols)
        if nodata is not None:
            grid[grid == nodata] = np.nan
        depth = grid[::-1, :]                       # rows south -> north
        if values == "elevation":
            depth = -depth
        _check_sign(depth, str(path), values, f"append '#depth' to the file name: {Path(path).name}#depth",
                    f"drop the '#depth' suffix of {Path(path).name}")
        north = n0 + dyn * np.arange(nrows)
        east = e0 + dxe * np.arange(ncols)
        return cls(north, east, depth, name=Path(path).stem, source=str(path))

    @classmethod
    def from_netcdf(cls, path, variable: str | None = None) -> "GridSeabed":
        """Load a NetCDF-4 / HDF5 grid (``.nc``) with h5netcdf.

        Parameters
        ----------
        path : str or path-like
            File name.
        variable : str, optional
            Data variable; default the first of ``depth``, ``elevation``,
            ``z``, ``height``, ``band1`` (case-insensitive), else the one 2-D variable with a CF ``positive`` attribute or a depth/height/elevation/altitude ``standard_name``.

        Notes
        -----
        Coordinates: 1-D variables named ``north``/``northing`` and
        ``east``/``easting``; or ``x`` and ``y``, which follow this
        project's NED convention (x north, y east) unless their CF
        ``standard_name`` says otherwise (``projection_x_coordinate`` is
        easting, ``projection_y_coordinate`` northing, as GDAL writes).
        Geographic grids (1-D ``lat``/``lon`` or ``latitude``/``longitude``
        in degrees, or CF ``standard_name`` latitude/longitude, used when
        no metric coordinates are present) are projected to a local metric
        frame about the grid centre (:func:`local_metric_axes`); the origin
        ``(lat0, lon0)`` is kept in ``geographic_origin``. Sign: ``depth`` is positive down, ``elevation`` and ``z``
        positive up; a CF ``positive`` attribute ("up"/"down") overrides
        the name. ``_FillValue``/``missing_value`` cells become NaN (an
        error); ``scale_factor``/``add_offset`` are applied. The data
        variable's two dimensions may be in either order.
        """
        p = Path(path)
        if not p.is_file():
            raise SeabedError(f"{path}: NetCDF file not found")
        try:
            import h5netcdf
        except ImportError as exc:          # pragma: no cover - dependency
            raise SeabedError(f"{path}: reading NetCDF needs h5netcdf ({exc})") from None
        try:
            f = h5netcdf.File(str(p), "r")
        except ImportError as exc:          # h5netcdf >= 1.5 makes h5py optional
            raise SeabedError(f"{path}: reading NetCDF needs the h5py package "
                              f"({exc})") from None
        except Exception as exc:   # h5py raises OSError subclasses and more
            raise SeabedError(f"{path}: cannot read NetCDF file ({type(exc).__name__}: "
                              f"{exc})".replace("\n", " ")) from None
        with f:
            names = {k.lower(): k for k in f.variables}
            roles: dict[str, tuple[str, int]] = {}
            geographic = []
            for low, key in names.items():
                var = f.variables[key]
                std = var.attrs.get("standard_name", "")
                std = (std.decode() if isinstance(std, bytes) else str(std)).lower()
                if low in ("lon", "lat", "longitude", "latitude") or std in (
                        "longitude", "latitude"):
                    geographic.append(key)
                    continue
                role = None
                if std == "projection_y_coordinate":
                    role = "north"
                elif std == "projection_x_coordinate":
                    role = "east"
                elif low in ("north", "northing", "x"):
                    role = "north"
                elif low in ("east", "easting", "y"):
                    role = "east"
                if role and len(var.dimensions) == 1:
                    # named north/east beat bare x/y and standard names beat names
                    prio = 2 if std.startswith("projection_") else (
                        1 if low in ("north", "northing", "east", "easting") else 0)
                    if role not in roles or prio > roles[role][1]:
                        roles[role] = (key, prio)
            geo = None
            if ("north" not in roles or "east" not in roles) and geographic:
                geo = _geographic_roles(f, geographic, path)
                roles = {"north": (geo[0], 0), "east": (geo[1], 0)}
            for role in ("north", "east"):
                if role not in roles:
                    raise SeabedError(f"{path}: no {role} coordinate variable "
                                      f"(expected 'north'/'east' or 'x'/'y')")
            xkey, ykey = roles["north"][0], roles["east"][0]
            if variable is None:
                for cand in ("depth", "elevation", "z", "height", "band1"):
                    if cand in names:
                        variable = names[cand]
                        break
                else:
                    variable = _data_by_attributes(f)
                if variable is None:
                    raise SeabedError(f"{path}: no elevation variable: none named 'depth', 'elevation' "
                                      "or 'z' (variables: " + ", ".join(sorted(f.variables)) + ")")
            elif variable not in f.variables:
                raise SeabedError(f"{path}: no variable {variable!r}")
            var = f.variables[variable]
            xdim = f.variables[xkey].dimensions[0]
            ydim = f.variables[ykey].dimensions[0]
            dims = tuple(var.dimensions)
            if sorted(dims) != sorted((xdim, ydim)) or len(dims) != 2:
                raise SeabedError(f"{path}: variable {variable!r} has dimensions {dims}, "
                                  f"expected ({xdim!r}, {ydim!r})")
            data = np.array(var[...], dtype=float)
            for attr in ("_FillValue", "missing_value"):
                if attr in var.attrs:
                    data[data == float(np.asarray(var.attrs[attr]).ravel()[0])] = np.nan
            if "scale_factor" in var.attrs:
                data = data * float(np.asarray(var.attrs["scale_factor"]).ravel()[0])
            if "add_offset" in var.attrs:
                data = data + float(np.asarray(var.attrs["add_offset"]).ravel()[0])
            if dims[0] != xdim:
                data = data.T
            positive = var.attrs.get("positive")
            if isinstance(positive, bytes):
                positive = positive.decode()
            if positive is not None:
                positive = str(positive).lower()
                if positive not in ("up", "down"):
                    raise SeabedError(f"{path}: {variable!r} has positive={positive!r}, "
                                      "expected 'up' or 'down'")
            else:
                std = var.attrs.get("standard_name", b"")
                std = (std.decode() if isinstance(std, bytes) else str(std)).lower()
                positive = "down" if variable.lower() == "depth" or "depth" in std else "up"
            if positive == "up":
                data = -data
            _check_sign(data, str(path), "elevation" if positive == "up" else "depth",
                        f"give {variable!r} the attribute positive=\"down\" or name it 'depth'",
                        f"give {variable!r} the attribute positive=\"up\" or name it 'elevation'")
            xs = np.array(f.variables[xkey][...], dtype=float)
            ys = np.array(f.variables[ykey][...], dtype=float)
        origin = None
        if geo is not None:                  # degrees -> the local metric frame
            xs, ys, origin = local_metric_axes(xs, ys, str(path))
        grid = cls(xs, ys, data, name=p.stem, source=str(path))
        grid.geographic_origin = origin
        return grid

    @classmethod
    def from_bag(cls, path) -> "GridSeabed":
        """Load a Bathymetric Attributed Grid (BAG 1.x / 2.x, HDF5) with h5py.

        Reads ``BAG_root/elevation`` (metres, positive up; the BAG no-data
        value 1000000 becomes NaN, an error) and the grid geometry from the
        ISO 19115 metadata in ``BAG_root/metadata``: the corner points
        (``gmd:cornerPoints``, the south-west and north-east node, easting
        then northing in the file's projected coordinate system, usually
        UTM). Row 0 of the elevation array is the southernmost row. The
        frame is the file's own: ``x`` = northing, ``y`` = easting (m).
        """
        p = Path(path)
        if not p.is_file():
            raise SeabedError(f"{path}: BAG file not found")
        try:
            import h5py
        except ImportError as exc:          # pragma: no cover - dependency
            raise SeabedError(f"{path}: reading BAG needs h5py ({exc})") from None
        try:
            f = h5py.File(str(p), "r")
        except Exception as exc:  # noqa: BLE001 - h5py raises OSError subclasses and more
            raise SeabedError(f"{path}: cannot read BAG file ({type(exc).__name__}: "
                              f"{exc})".replace("\n", " ")) from None
        with f:
            if "BAG_root/elevation" not in f:
                raise SeabedError(f"{path}: not a BAG file (no BAG_root/elevation dataset)")
            elev = np.array(f["BAG_root/elevation"][...], dtype=float)
            if elev.ndim != 2:
                raise SeabedError(f"{path}: BAG_root/elevation has {elev.ndim} dimensions, expected 2")
            meta = f["BAG_root/metadata"][...] if "BAG_root/metadata" in f else None
        if meta is None:
            raise SeabedError(f"{path}: BAG without BAG_root/metadata (the grid geometry)")
        text = b"".join(np.asarray(meta).ravel().tolist()) if np.asarray(meta).dtype.kind == "S" else \
            "".join(str(v) for v in np.asarray(meta).ravel()).encode()
        corners = _bag_corners(text, str(path))
        (e0, n0), (e1, n1) = corners
        nrows, ncols = elev.shape
        if nrows < 2 or ncols < 2:
            raise SeabedError(f"{path}: BAG grid of {nrows} x {ncols} nodes; need at least 2 x 2")
        if max(abs(e0), abs(e1)) <= 180.0 and max(abs(n0), abs(n1)) <= 90.0 and abs(e1 - e0) < 1.0:
            raise SeabedError(f"{path}: BAG corner points {corners} look like degrees; only BAGs in a "
                              "projected (metric) coordinate system are supported")
        elev[elev >= 1.0e6 - 1.0] = np.nan       # BAG no-data value
        depth = -elev
        _check_sign(depth, str(path), "elevation", "BAG elevations are positive up by definition; "
                    "the file was written with the wrong sign", "")
        north = np.linspace(n0, n1, nrows)
        east = np.linspace(e0, e1, ncols)
        return cls(north, east, depth, name=p.stem, source=str(path))


def _data_by_attributes(f):
    """The one 2-D variable with a CF ``positive`` attribute or a depth /
    height / elevation / altitude ``standard_name``, else None."""
    found = []
    for key, var in f.variables.items():
        if len(var.dimensions) != 2:
            continue
        std = var.attrs.get("standard_name", b"")
        std = (std.decode() if isinstance(std, bytes) else str(std)).lower()
        if "positive" in var.attrs or any(w in std for w in ("depth", "height", "elevation", "altitude")):
            found.append(key)
    return found[0] if len(found) == 1 else None


def _geographic_roles(f, geographic, path):
    """(lat variable, lon variable) of a CF geographic grid."""
    lat = lon = None
    for key in geographic:
        var = f.variables[key]
        std = var.attrs.get("standard_name", "")
        std = (std.decode() if isinstance(std, bytes) else str(std)).lower()
        low = key.lower()
        if len(var.dimensions) != 1:
            raise SeabedError(f"{path}: geographic coordinate {key!r} is not 1-D (curvilinear grids "
                              "are not supported)")
        if std == "latitude" or (not std and low in ("lat", "latitude")):
            lat = lat or key
        elif std == "longitude" or (not std and low in ("lon", "longitude")):
            lon = lon or key
    if lat is None or lon is None:
        raise SeabedError(f"{path}: geographic grid needs both a latitude and a longitude "
                          f"coordinate variable (found {geographic})")
    return lat, lon


def _bag_corners(xml: bytes, path: str):
    """South-west and north-east corner nodes (easting, northing) from BAG metadata."""
    try:
        from lxml import etree
        root = etree.fromstring(xml.strip(b"\x00 \n"))
    except Exception as exc:  # noqa: BLE001 - lxml raises several types
        raise SeabedError(f"{path}: BAG metadata is not XML ({type(exc).__name__}: {exc})") from None
    for el in root.iter():
        if isinstance(el.tag, str) and el.tag.rsplit("}", 1)[-1] == "coordinates" and el.text:
            try:
                pts = [tuple(float(v) for v in pt.split(",")) for pt in el.text.split()]
            except ValueError:
                break
            if len(pts) == 2 and all(len(pt) == 2 for pt in pts):
                return pts
            break
    raise SeabedError(f"{path}: BAG metadata has no corner points (gmd:cornerPoints/gml:coordinates "
                      "'x1,y1 x2,y2')")


#: WGS 84 ellipsoid (semi-major axis m, first eccentricity squared)
_WGS84_A, _WGS84_E2 = 6378137.0, 6.69437999014e-3


def local_metric_axes(lat, lon, source: str = "<array>"):
    """Project geographic axes (degrees) to this project's local metric frame.

    Local equirectangular projection about the grid centre
    ``(lat0, lon0)`` on the WGS 84 ellipsoid: ``x = M(lat0) * (lat - lat0)``
    (north) and ``y = N(lat0) * cos(lat0) * (lon - lon0)`` (east), with
    ``M`` and ``N`` the meridional and prime-vertical radii of curvature
    (angles in radians). A regular lat/lon grid stays a regular metric grid.
    Distances are exact along the central meridian and parallel; east
    distances elsewhere are off by the factor ``cos(lat) / cos(lat0)``:
    about ``tan(lat0) * (lat - lat0)``, e.g. 0.15 % at the north and south
    edges of a 0.1 deg tall grid at 60 deg N, 0.03 % at 20 deg N.

    Returns ``(x, y, (lat0, lon0))``.
    """
    la = np.asarray(lat, float)
    lo = np.asarray(lon, float)
    if la.size and not (np.all(np.isfinite(la)) and np.all(np.abs(la) <= 90.0)):
        raise SeabedError(f"{source}: latitude values {float(np.nanmin(la)):g} .. {float(np.nanmax(la)):g} "
                          "lie outside [-90, 90] degrees")
    if lo.size and not (np.all(np.isfinite(lo)) and np.all((lo >= -180.0) & (lo <= 360.0))):
        raise SeabedError(f"{source}: longitude values {float(np.nanmin(lo)):g} .. {float(np.nanmax(lo)):g} "
                          "lie outside [-180, 360] degrees")
    lat0 = 0.5 * (float(la.min()) + float(la.max()))
    lon0 = 0.5 * (float(lo.min()) + float(lo.max()))
    if abs(lat0) > 85.0:
        raise SeabedError(f"{source}: grid centre at latitude {lat0:g} deg: the local projection "
                          "is not usable within 5 deg of a pole")
    phi = math.radians(lat0)
    w = math.sqrt(1.0 - _WGS84_E2 * math.sin(phi) ** 2)
    m_rad = _WGS84_A * (1.0 - _WGS84_E2) / w ** 3
    n_rad = _WGS84_A / w
    x = m_rad * np.radians(la - lat0)
    y = n_rad * math.cos(phi) * np.radians(lo - lon0)
    return x, y, (lat0, lon0)


def _check_sign(depth, source: str, marked_as: str, how_to_mark: str, how_to_unmark: str) -> None:
    """Refuse a grid whose values, read with the sign they are marked with,
    put most of the seabed above the sea surface."""
    d = np.asarray(depth, float)
    fin = d[np.isfinite(d)]
    if not fin.size:
        return
    med = float(np.median(fin))
    if med < 0.0:
        n = int(np.count_nonzero(fin < 0.0))
        if marked_as == "elevation":
            raise SeabedError(f"{source}: read as elevations (positive up), {n} of {fin.size} cells put the "
                              f"seabed above the sea surface (median {-med:+g} m): the values look like "
                              f"depths; mark them as depths ({how_to_mark})")
        raise SeabedError(f"{source}: read as depths (positive down), {n} of {fin.size} cells put the "
                          f"seabed above the sea surface (median {med:g} m): the values look like "
                          f"elevations; mark them as elevations ({how_to_unmark})")


def _first_root(A: float, B: float, C: float, length: float) -> float | None:
    """Smallest σ in [0, length] with Aσ² + Bσ + C = 0, given C < 0.

    Returns 0.0 when ``C >= 0`` (already at or below the surface) and
    ``None`` when there is no root in the interval.
    """
    if C >= 0.0:
        return 0.0
    tol = 1e-12 * (1.0 + length)
    if A == 0.0:
        if B <= 0.0:
            return None
        r = -C / B
        return min(r, length) if r <= length + tol else None
    disc = B * B - 4.0 * A * C
    if disc < 0.0:
        return None
    q = -0.5 * (B + math.copysign(math.sqrt(disc), B))
    best = None
    for r in ((q / A, C / q) if q != 0.0 else (-B / (2.0 * A),)):
        if -tol <= r <= length + tol and (best is None or r < best):
            best = r
    if best is None:
        return None
    return min(max(best, 0.0), length)


def _is_number(tok: str) -> bool:
    try:
        float(tok)
    except ValueError:
        return False
    return True


def _read_text(path, what: str) -> str:
    p = Path(path)
    if not p.exists():
        raise SeabedError(f"{path}: {what} file not found")
    try:
        return p.read_text(encoding="ascii", errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise SeabedError(f"{path}: cannot read {what} ({type(exc).__name__}: "
                          f"{exc})".replace("\n", " ")) from None


def save_esri_ascii(path, x, y, depth, *, values: str = "elevation",
                    nodata: float = -9999.0) -> None:
    """Write a grid as ESRI ASCII (the inverse of ``GridSeabed.from_esri_ascii``).

    Parameters
    ----------
    path : str or path-like
        Output file.
    x, y : array_like
        North (rows) and east (columns) node coordinates (m), regular.
    depth : array_like, shape (len(x), len(y))
        Depth (m, positive down); NaN cells are written as ``nodata``.
    values : {"elevation", "depth"}
        Sign convention of the written values (see ``from_esri_ascii``).
    nodata : float
        NODATA marker.

    Notes
    -----
    Writes ``xllcenter``/``yllcenter`` and ``cellsize`` (``dx``/``dy`` if
    the spacings differ), rows from north to south, 17 significant digits
    so that a round trip is exact.
    """
    if values not in ("elevation", "depth"):
        raise SeabedError(f"{path}: values={values!r} must be 'elevation' or 'depth'")
    xa, fx = _check_axis(x, "x (north)", str(path))
    ya, fy = _check_axis(y, "y (east)", str(path))
    d = np.array(depth, dtype=float)
    if d.shape != (xa.size, ya.size):
        raise SeabedError(f"{path}: depth has shape {d.shape}, expected "
                          f"{(xa.size, ya.size)} = (len(x), len(y))")
    if fx:
        d = d[::-1, :]
    if fy:
        d = d[:, ::-1]
    hx = (xa[-1] - xa[0]) / (xa.size - 1)
    hy = (ya[-1] - ya[0]) / (ya.size - 1)
    v = -d if values == "elevation" else d.copy()
    v[~np.isfinite(v)] = nodata
    hx, hy, nodata = float(hx), float(hy), float(nodata)
    lines = [f"ncols {ya.size}", f"nrows {xa.size}",
             f"xllcenter {float(ya[0])!r}", f"yllcenter {float(xa[0])!r}"]
    if abs(hx - hy) <= 1e-12 * max(hx, hy):
        lines.append(f"cellsize {hy!r}")
    else:
        lines += [f"dx {hy!r}", f"dy {hx!r}"]
    lines.append(f"NODATA_value {nodata!r}")
    for row in v[::-1, :]:
        lines.append(" ".join("%.17g" % val for val in row))
    Path(path).write_text("\n".join(lines) + "\n", encoding="ascii")


# ---------------------------------------------------------------------------
# loader
# ---------------------------------------------------------------------------
def _table3() -> Seabed:
    return GaussianSeabed(TABLE3_BASE_DEPTH, TABLE3, name="table3")


def _profile2d() -> Seabed:
    return Profile2D()


def _flat() -> Seabed:
    return FlatSeabed(FLAT_DEPTH, name="flat")


#: Built-in terrain names accepted by :func:`load_seabed`.
BUILTIN_SEABEDS = {"table3": _table3, "profile2d": _profile2d, "flat": _flat}


# ---------------------------------------------------------------------------
# seeded random Gaussian seabeds (Monte Carlo)
# ---------------------------------------------------------------------------
class RandomRanges(NamedTuple):
    """Ranges of the features of a random Gaussian seabed (all uniform).

    Positions are drawn relative to a reference line (the Table 3 mission's
    start-goal diagonal by default): an along-line fraction in [0, 1] and a
    signed perpendicular offset, so every seabed has its features where the
    vehicle goes, as Table 3 has.
    """

    height: tuple[float, float]      #: feature height h (m, raises the seabed)
    sigma: tuple[float, float]       #: width σ (m), the paper's Cov
    offset: tuple[float, float]      #: perpendicular distance from the line (m)
    line_start: tuple[float, float]  #: (x, y) of the line's start (m)
    line_end: tuple[float, float]    #: (x, y) of the line's end (m)
    base_depth: float                #: depth far from all features (m)


#: Ranges around Table 3's (components.seabed.TABLE3): heights 15-26 m and
#: widths 35-120 m are Table 3's own extremes; Table 3's centres lie 0-283 m
#: from the mission diagonal (-400, -400) -> (400, 400) (GF4, GF6 on it, GF1
#: and GF2 283 m off), so centres are drawn uniformly along that diagonal and
#: uniformly within ±283 m of it. Base depth as Table 3 (100 m).
RANDOM_RANGES = RandomRanges(height=(15.0, 26.0), sigma=(35.0, 120.0),
                             offset=(-400.0 * math.sqrt(0.5), 400.0 * math.sqrt(0.5)),
                             line_start=(-400.0, -400.0), line_end=(400.0, 400.0),
                             base_depth=TABLE3_BASE_DEPTH)
#: Largest number of features a ``random<n>:<seed>`` string may ask for.
RANDOM_MAX_FEATURES = 50
_RANDOM_SEED_MAX = 2 ** 63 - 1


def random_gaussian_seabed(seed: int, n: int = 7,
                           ranges: RandomRanges = RANDOM_RANGES) -> GaussianSeabed:
    """A seeded random sum of ``n`` Gaussian features (eq 23).

    The generator is ``numpy.random.Generator(PCG64(seed))``; it draws, in
    this order, ``n`` along-line fractions U(0, 1), ``n`` perpendicular
    offsets U(offset), ``n`` heights U(height) and ``n`` widths U(sigma).
    A feature at fraction f and offset o sits at
    ``start + f·(end − start) + o·n̂`` with n̂ the unit normal of the line
    rotated +90° (towards +y for a line along +x). Same seed, same seabed,
    on every platform (numpy's PCG64 stream and uniform transform are
    stable). Features are named ``R1`` … ``Rn``; the seabed is named
    ``random<n>:<seed>``.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) \
            or not 0 <= int(seed) <= _RANDOM_SEED_MAX:
        raise SeabedError(f"random seabed: seed={seed!r} must be an integer in [0, 2**63 - 1]")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) \
            or not 1 <= int(n) <= RANDOM_MAX_FEATURES:
        raise SeabedError(f"random seabed: n={n!r} features must be an integer in "
                          f"[1, {RANDOM_MAX_FEATURES}]")
    seed, n = int(seed), int(n)
    (xa, ya), (xb, yb) = ranges.line_start, ranges.line_end
    length = math.hypot(xb - xa, yb - ya)
    if not length > 0.0:
        raise SeabedError("random seabed: line_start and line_end must differ")
    tx, ty = (xb - xa) / length, (yb - ya) / length
    nx, ny = -ty, tx
    rng = np.random.Generator(np.random.PCG64(seed))
    frac = rng.uniform(0.0, 1.0, n)
    off = rng.uniform(*ranges.offset, n)
    height = rng.uniform(*ranges.height, n)
    sigma = rng.uniform(*ranges.sigma, n)
    feats = [GaussianFeature(f"R{k + 1}",
                             x=float(xa + frac[k] * (xb - xa) + off[k] * nx),
                             y=float(ya + frac[k] * (yb - ya) + off[k] * ny),
                             height=float(height[k]), sigma=float(sigma[k]))
             for k in range(n)]
    return GaussianSeabed(ranges.base_depth, feats, name=f"random{n}:{seed}")


def parse_random_spec(spec: str) -> tuple[int, int] | None:
    """``"random7:42"`` -> ``(7, 42)``; ``None`` when ``spec`` is not of the
    ``random<n>:<seed>`` form (case and surrounding blanks ignored).

    Raises
    ------
    SeabedError
        The form is recognised (``random…:``) but ``n`` or the seed is not a
        valid integer.
    """
    key = spec.strip().lower()
    if not key.startswith("random") or ":" not in key:
        return None
    head, _, tail = key.partition(":")
    count = head[len("random"):]
    if not count.isdigit() or not tail.strip().isdigit():
        raise SeabedError(f"terrain {spec!r}: expected random<n>:<seed> with integers n in "
                          f"[1, {RANDOM_MAX_FEATURES}] and seed >= 0, e.g. random7:42")
    return int(count), int(tail.strip())


def load_seabed(spec: str, search_dirs: Iterable[str | os.PathLike] = ()) -> Seabed:
    """Build the seabed named by a terrain string.

    Parameters
    ----------
    spec : str
        A built-in name (``"table3"``, ``"profile2d"``, ``"flat"``; case and
        surrounding blanks ignored), ``random<n>:<seed>`` (a seeded random
        Gaussian seabed, :func:`random_gaussian_seabed`; ``random7:<seed>``
        is the Monte Carlo study's) or a path to an ESRI ASCII grid
        (``.asc``) or a NetCDF grid (``.nc``). An ESRI path may end in
        ``#depth`` or ``#elevation`` to choose the sign convention of its
        values (default ``#elevation``: depth = −value).
    search_dirs : iterable of path-like
        Folders searched, in order, for a relative path not found relative
        to the current directory.

    Returns
    -------
    Seabed

    Raises
    ------
    SeabedError
        Unknown name, missing file (the message lists what was tried),
        unsupported suffix, or a file that cannot be read.
    """
    if not isinstance(spec, str):
        raise SeabedError(f"terrain {spec!r} must be a string")
    key = spec.strip()
    if key.lower() in BUILTIN_SEABEDS:
        return BUILTIN_SEABEDS[key.lower()]()
    rnd = parse_random_spec(key)
    if rnd is not None:
        return random_gaussian_seabed(rnd[1], rnd[0])
    if not key:
        raise SeabedError("terrain is empty; use one of "
                          f"{', '.join(sorted(BUILTIN_SEABEDS))} or a .asc/.nc path")
    values = "elevation"
    fragment = "#" in key
    if fragment:
        key, frag = key.rsplit("#", 1)
        if frag.lower() not in ("depth", "elevation"):
            raise SeabedError(f"terrain {spec!r}: suffix '#{frag}' must be "
                              "'#depth' or '#elevation'")
        values = frag.lower()
    p = Path(key).expanduser()
    tried = [p] if p.is_absolute() else [Path.cwd() / p] + [Path(d) / p for d in search_dirs]
    found = next((c for c in tried if c.is_file()), None)
    suffix = p.suffix.lower()
    if found is None:
        looks_like_file = suffix in (".asc", ".nc", ".bag") or os.sep in key or "/" in key
        what = "file not found" if looks_like_file else "unknown terrain name and no such file"
        raise SeabedError(f"terrain {spec!r}: {what}; built-ins are "
                          f"{', '.join(sorted(BUILTIN_SEABEDS))}; tried "
                          f"{', '.join(str(c) for c in tried)}")
    if suffix == ".asc":
        return GridSeabed.from_esri_ascii(found, values=values)
    if suffix == ".nc":
        if fragment:
            raise SeabedError(f"terrain {spec!r}: '#{values}' applies to .asc files; "
                              "NetCDF files state their sign by variable name")
        return GridSeabed.from_netcdf(found)
    if suffix == ".bag":
        if fragment:
            raise SeabedError(f"terrain {spec!r}: '#{values}' applies to .asc files; "
                              "BAG elevations are positive up by definition")
        return GridSeabed.from_bag(found)
    raise SeabedError(f"terrain {spec!r}: unsupported file type {suffix or '(none)'!r}; "
                      "expected .asc (ESRI ASCII), .nc (NetCDF) or .bag (BAG)")
