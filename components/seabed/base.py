"""The seabed interface and the beam ray cast shared by every seabed model.

Frames and signs: x north, y east, z down (NED, the project's earth frame),
all lengths in metres. Every model returns the seabed *depth* below the sea
surface, positive down; its gradient ``(∂depth/∂x, ∂depth/∂y)`` is
dimensionless.

:class:`Seabed` declares the queries (depth, gradient, curvature bound) and
implements :meth:`Seabed.ray_intersect`, the ray/seabed intersection the
echo sounders use: a ray march with provably safe steps (from the slope and
curvature bounds each model declares) and a bracketed Newton refinement.
Models with a cheaper or exact method override it (the grid walks its
cells). ``docs/seabed_and_sounders.md`` explains the algorithm and its
guarantees.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["SeabedError", "SeabedOutOfBounds", "SeabedNoData", "Seabed", "RAY_TOLERANCE", "finite_number"]


class SeabedError(ValueError):
    """A seabed cannot be built or loaded (bad file, bad data, bad name)."""


class SeabedOutOfBounds(SeabedError):
    """A point lies outside the horizontal extent of a gridded seabed."""


class SeabedNoData(SeabedOutOfBounds):
    """A point (of the vehicle or a beam) lies over a hole of a gridded seabed
    (NODATA): outside the data as off its edge."""


def finite_number(name: str, label: str, value) -> float:
    """``value`` as a float, or :class:`SeabedError` ``"<name>: <label>=<value>
    must be a finite number"`` (the check every model's constructor makes)."""
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SeabedError(f"{name}: {label}={value!r} must be a finite number")
    return float(value)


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
        The closed-form cases here (origin on or below the seabed, vertical
        ray, ``f`` never increasing); everything else :meth:`_march`.
        """
        if origin is None:
            origin = self.depth_and_gradient(x, y)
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
        return self._march(x, y, z, ex, ey, ez, s_max, f, gx, gy, ch, lam)

    def _march(self, x, y, z, ex, ey, ez, s_max, f, gx, gy, ch, lam) -> float | None:
        """March a slanted ray from ``s = 0`` (where ``f < 0``, gradient
        ``(gx, gy)``) to the first sign change of ``f``, refined by
        :meth:`_refine`; ``None`` when ``s_max`` comes first.

        From a point with ``f < 0`` and slope ``g = f'(s)`` a step is safe
        when the bounds cannot reach zero inside it: the Lipschitz bound
        ``f' <= lam = ez + L·ch`` (``L`` = :attr:`max_slope`, ``ch`` the
        horizontal part of the direction) and the curvature bound
        ``f(s+Δ) <= f + gΔ + ½M·ch²Δ²`` (``M`` = :meth:`curvature_bound`).
        Near a transversal hit the curvature step converges quadratically.
        When the safe step is shorter than :attr:`ray_spacing` the march
        probes ahead (a Newton step, over-shot by 10 %, at most
        ``ray_spacing``), so only stretches shorter than ``ray_spacing`` are
        ever left unchecked: a ray can pass through the seabed there only by
        less than ``M·ch²·ray_spacing²/8`` (a graze). One loop, no helper
        calls or module lookups per step: it runs for every beam of every ping.
        """
        dg = self.depth_and_gradient
        inf, sqrt = math.inf, math.sqrt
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
                window = inf
                m = m_glob
            a = m * half_c2
            step = -f / lam
            if a == 0.0:                   # f exactly linear along the ray
                if g <= 0.0:
                    return None
                step = max(step, -f / g)
            elif a < inf:
                disc = sqrt(g * g - 4.0 * a * f)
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
