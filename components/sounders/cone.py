"""The first return of a conical echo-sounder beam: the shortest range to the
seabed inside the cone (``docs/seabed_and_sounders.md``, section 4).

A single-beam echo sounder insonifies a cone of full angle β (the −3 dB beam
width, typically 5–20°; Lurton, *An Introduction to Underwater Acoustics*,
2nd ed., 2010, §8.2). Its bottom detector reports the first echo above the
threshold, which comes from the seabed point nearest the transducer inside
the cone, not from the point on the beam axis: on a slope the reading is
shorter than the axis range (the "footprint" error of single-beam surveys,
IHO S-44 / Lurton §8.2.1). With the transducer at P, axis a and half angle
β/2 the reading is

    r = min |S − P|   over seabed points S with angle(S − P, a) ≤ β/2.

For a plane seabed this has the closed form ``D`` when the plane's normal
direction n (from P towards the plane) lies inside the cone and
``D / cos(γ − β/2)`` otherwise, with D the perpendicular distance and γ the
angle between a and n (the test checks it). For a general seabed the search
here is:

1. a fan: the axis and :data:`FAN_RING` directions on the cone's rim, each
   ray-cast exactly
   (:meth:`components.seabed.Seabed.ray_intersect`); the nearest is the start
   (when none hits, the cone direction nearest the normal of the seabed
   below the vehicle);
2. tangent-plane iteration: at the current hit S with unit seabed normal n,
   the nearest point of the tangent plane lies along n; the next direction is
   the direction inside the cone closest to n (n itself when inside, else the
   rim direction in the plane of a and n), which is exact for a plane in one
   step. It stops when the range changes by less than :data:`CONE_TOLERANCE`
   or grows (the best range found is kept), after at most
   :data:`MAX_ITERATIONS` steps.

Step 2 finds the nearest point of the seabed patch the fan's best ray falls
on; a closer patch that no fan ray touches (a feature narrower than the fan's
spacing, about β/2 · r · 2π/8 at the rim) can be missed, as the axis ray
alone would.
"""
from __future__ import annotations

import math

__all__ = ["FAN_RING", "CONE_TOLERANCE", "MAX_ITERATIONS", "ConeBeam"]

#: Directions on the rim of the start fan.
FAN_RING = 8
#: Range change (m) below which the tangent-plane iteration stops.
CONE_TOLERANCE = 1e-7
#: Most tangent-plane steps per beam and ping.
MAX_ITERATIONS = 8


class ConeBeam:
    """The shortest range inside one beam's cone of full angle ``width`` (rad).

    Stateless apart from its fan's (cos, sin) table, built once.
    """

    def __init__(self, width: float):
        if not 0.0 < width < math.pi:
            raise ValueError(f"cone width {width!r} rad must lie in (0, pi)")
        self.half = h = 0.5 * width
        self.cos_half = math.cos(h)
        self._fan = tuple((math.cos(rho), math.sin(rho), math.cos(phi), math.sin(phi))
                          for rho in (h,)
                          for phi in (2.0 * math.pi * k / FAN_RING for k in range(FAN_RING)))

    def first_return(self, seabed, x: float, y: float, z: float,
                     axis: tuple[float, float, float], psi: float, s_max: float, origin
                     ) -> float | None:
        """Shortest range (m) to the seabed inside the cone about ``axis`` (a
        unit vector, NED) from ``(x, y, z)``; ``None`` when no direction of
        the fan or the iteration meets the seabed within ``s_max``.

        ``psi`` (rad) fixes the fan's azimuth reference (starboard), so the
        same pose always casts the same rays.
        """
        ax, ay, az = axis
        # an orthonormal pair across the axis: horizontal starboard b2, b1 = b2 x a
        b2x, b2y = -math.sin(psi), math.cos(psi)
        along = b2x * ax + b2y * ay          # keep b2 exactly perpendicular to the axis
        b2x, b2y, b2z = b2x - along * ax, b2y - along * ay, -along * az
        n2 = math.sqrt(b2x * b2x + b2y * b2y + b2z * b2z)
        b2x, b2y, b2z = b2x / n2, b2y / n2, b2z / n2
        b1x, b1y, b1z = b2y * az - b2z * ay, b2z * ax - b2x * az, b2x * ay - b2y * ax
        cast = seabed.ray_intersect
        best = cast(x, y, z, ax, ay, az, s_max, origin)
        best_e = axis
        for cr, sr, cp, sp in self._fan:
            ex = cr * ax + sr * (cp * b1x + sp * b2x)
            ey = cr * ay + sr * (cp * b1y + sp * b2y)
            ez = cr * az + sr * (cp * b1z + sp * b2z)
            s = cast(x, y, z, ex, ey, ez, s_max, origin)
            if s is not None and (best is None or s < best):
                best, best_e = s, (ex, ey, ez)
        if best is None:     # no fan ray hits: start from the normal of the seabed below
            d = self._toward(axis, origin[1], origin[2])
            if d is not None:
                best = cast(x, y, z, d[0], d[1], d[2], s_max, origin)
                best_e = d
        if best is None or best <= 0.0:
            return best
        return self._refine(seabed, x, y, z, axis, best, best_e, s_max, origin)

    def _toward(self, axis, gx: float, gy: float):
        """The direction inside the cone closest to the seabed normal of
        gradient ``(gx, gy)`` (towards the seabed from above); ``None`` when
        the normal is the axis reversed."""
        ax, ay, az = axis
        # seabed surface Z = depth(X, Y): normal (gx, gy, -1); towards it from above: (-gx, -gy, 1)
        gn = math.sqrt(gx * gx + gy * gy + 1.0)
        nx, ny, nz = -gx / gn, -gy / gn, 1.0 / gn
        c = nx * ax + ny * ay + nz * az
        if c >= self.cos_half:
            return nx, ny, nz
        px, py, pz = nx - c * ax, ny - c * ay, nz - c * az      # the rim direction in the plane of a and n
        pn = math.sqrt(px * px + py * py + pz * pz)
        if pn == 0.0:
            return None
        ch, sh = self.cos_half, math.sin(self.half)
        return ch * ax + sh * px / pn, ch * ay + sh * py / pn, ch * az + sh * pz / pn

    def _refine(self, seabed, x, y, z, axis, best, e, s_max, origin):
        """Tangent-plane iteration from the fan's nearest hit (step 2)."""
        for _ in range(MAX_ITERATIONS):
            gx, gy = seabed.gradient(x + best * e[0], y + best * e[1])
            d = self._toward(axis, gx, gy)
            if d is None:
                break
            s = seabed.ray_intersect(x, y, z, d[0], d[1], d[2], s_max, origin)
            if s is None or s >= best - CONE_TOLERANCE:
                if s is not None and s < best:
                    best = s
                break
            best, e = s, d
        return best
