"""Closed-form seabeds: flat, inclined plane, and the paper's Gaussian terrain.

``GaussianSeabed`` is the paper's eq 23,
``depth = base_depth − Σ h_n exp(−((x−x_n)² + (y−y_n)²) / (2 σ_n²))``
(the paper's ``Cov`` is σ): elevation features raise the seabed, so they are
subtracted from a base depth (depth is positive down). :data:`TABLE3` holds
the paper's Table 3 features, :data:`TABLE3_BASE_DEPTH` the base depth the
paper omits. ``FlatSeabed`` and ``PlaneSeabed`` are the closed-form test
cases. Each model declares the slope and curvature bounds the ray cast of
:class:`components.seabed.base.Seabed` steps with.
"""
from __future__ import annotations

import math
from typing import Iterable, NamedTuple, Sequence

import numpy as np

from .. import _compiled
from .base import Seabed, SeabedError, finite_number

_TOP = __package__.rsplit(".", 1)[0]     # components (tfcosim_components inside an FMU)

__all__ = ["FLAT_DEPTH", "PlaneSeabed", "FlatSeabed", "GaussianFeature", "TABLE3",
           "TABLE3_BASE_DEPTH", "GaussianSeabed"]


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
        self.depth0 = finite_number(name, "depth0", depth0)
        self.slope_x = finite_number(name, "slope_x", slope_x)
        self.slope_y = finite_number(name, "slope_y", slope_y)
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
        base_depth = finite_number(name, "base_depth", base_depth)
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
                finite_number(name, f"feature {f.name} {label}", getattr(f, label))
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
        self._bind()
        self.max_slope = sum(abs(f.height) * _INV_SQRT_E / f.sigma for f in feats)
        self.max_curvature = sum(abs(f.height) / f.sigma ** 2 for f in feats)

    def _bind(self) -> None:
        # eq (23) at one point: compiled when a copy for its source was built
        kernel = _compiled.load(_TOP, "seabed.gaussian_sum")
        self._depth, self._depth_and_gradient = kernel.depth, kernel.depth_and_gradient

    def __getstate__(self):
        # pickled and copied without the two functions (a compiled one does not pickle
        # by name); they are bound again on the way back
        return {k: v for k, v in self.__dict__.items() if k not in ("_depth", "_depth_and_gradient")}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._bind()

    def depth(self, x: float, y: float) -> float:
        """Eq (23) at one point (:func:`components.seabed.gaussian_sum.depth`)."""
        return self._depth(self._terms, self.base_depth, x, y)

    def depth_and_gradient(self, x: float, y: float):
        """Eq (23) and its gradient at one point
        (:func:`components.seabed.gaussian_sum.depth_and_gradient`)."""
        return self._depth_and_gradient(self._terms, self.base_depth, x, y)

    def depth_array(self, x, y) -> np.ndarray:
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        out = np.full(np.broadcast_shapes(x.shape, y.shape), self.base_depth)
        for xn, yn, h, k, _ in self._terms:
            dx = x - xn
            dy = y - yn
            out -= h * np.exp((dx * dx + dy * dy) * k)
        return out
