"""Seabed families of the scenario battery, written as grids the sounders ray-cast exactly.

Every family is a :class:`~components.seabed.grid.GridSeabed` over a straight
track along +x (north) from x = 0: ``depth = base_depth − elevation`` with the
elevation (m, positive up) a function of x alone (:func:`profile_seabed`), of
the distance across an oblique canyon (:func:`canyon_seabed`) or of (x, y)
(:func:`rough_hills_seabed`). The profiles are piecewise linear with their
kinks on grid nodes where the family has kinks (ridges, steps, canyon walls),
so the bilinear grid holds exactly the slopes and heights the family claims:

``ridge_elevation``
    a sharp triangular ridge, flank angle φ, height H (to half a cell's rise, so
    that the crest is a node), foot at ``x0``.
``sinusoid_elevation``
    ``A (1 − cos(2π (x − x0) / λ))`` over n periods: peak-to-peak 2A,
    steepest slope ``atan(2π A / λ)``.
``step_elevation``
    a rise (H > 0) or drop (H < 0) of |H| over one grid cell (a cliff, vertical
    to the grid's resolution) at ``x0``.
``canyon_seabed``
    a trapezoidal trench (depth D, wall angle β, floor width w) whose axis
    crosses the track at ``x0`` at an angle χ (90° = square across): along the
    track the walls climb at ``atan(tan β · sin χ)``.
``rough_hills_seabed``
    Gaussian hills (eq 23) on the track plus random roughness: white noise
    filtered by a Gaussian of correlation length ℓ (FFT), scaled to an RMS σ_r,
    seeded (numpy PCG64): the same seed gives the same seabed everywhere.
"""
from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

from .grid import GridSeabed

__all__ = ["BASE_DEPTH", "ridge_elevation", "sinusoid_elevation", "step_elevation", "profile_seabed",
           "canyon_seabed", "rough_hills_seabed", "hills_elevation"]

#: depth of the flat seabed around every feature (m), as Table 3's
BASE_DEPTH = 100.0


def ridge_elevation(x, x0: float, flank_deg: float, height: float, node: float = 0.0) -> np.ndarray:
    """A triangular ridge: rises at ``flank_deg`` from ``x0`` to ``height``, falls back as steeply.
    With ``node`` (the grid spacing, m) the flank's run is a whole number of
    cells, so the crest is a node: the height then differs from ``height`` by
    at most ``tan(flank) · node / 2``."""
    t = math.tan(math.radians(flank_deg))
    half = height / t if node <= 0.0 else max(1, round(height / t / node)) * node
    x = np.asarray(x, float)
    return np.clip(np.minimum(t * (x - x0), t * (x0 + 2.0 * half - x)), 0.0, None)


def sinusoid_elevation(x, x0: float, amplitude: float, wavelength: float, periods: int) -> np.ndarray:
    """``A (1 − cos(2π (x − x0)/λ))`` on ``[x0, x0 + n λ]``, 0 elsewhere."""
    x = np.asarray(x, float)
    inside = (x >= x0) & (x <= x0 + periods * wavelength)
    return np.where(inside, amplitude * (1.0 - np.cos(2.0 * math.pi * (x - x0) / wavelength)), 0.0)


def step_elevation(x, x0: float, rise: float, width: float) -> np.ndarray:
    """A linear rise of ``rise`` (m; negative = a drop) over ``width`` (m) from ``x0``."""
    x = np.asarray(x, float)
    return rise * np.clip((x - x0) / width, 0.0, 1.0)


def hills_elevation(x, y, hills: Sequence[tuple]) -> np.ndarray:
    """Gaussian hills (paper eq 23): ``Σ h exp(−((x−xc)² + (y−yc)²) / (2σ²))``, ``hills`` = (xc, yc, h, σ)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    out = np.zeros(np.broadcast(x, y).shape)
    for xc, yc, h, sig in hills:
        out += h * np.exp(-((x - xc) ** 2 + (y - yc) ** 2) / (2.0 * sig * sig))
    return out


def _axes(length: float, half_width: float, dx: float, dy: float):
    nx = int(round(length / dx))
    ny = int(round(2.0 * half_width / dy))
    return np.linspace(0.0, nx * dx, nx + 1), np.linspace(-0.5 * ny * dy, 0.5 * ny * dy, ny + 1)


def profile_seabed(elevation: Callable[[np.ndarray], np.ndarray], length: float, name: str,
                   dx: float = 0.5, half_width: float = 40.0, dy: float = 10.0) -> GridSeabed:
    """A grid whose depth depends on x only: ``BASE_DEPTH − elevation(x)`` on
    ``[0, length] × [−half_width, half_width]``."""
    xa, ya = _axes(length, half_width, dx, dy)
    d = BASE_DEPTH - np.asarray(elevation(xa), float)
    return GridSeabed(xa, ya, np.repeat(d[:, None], ya.size, axis=1), name=name, source=name)


def canyon_seabed(x0: float, depth: float, wall_deg: float, floor_width: float, cross_deg: float,
                  length: float, name: str, dx: float = 0.5, half_width: float = 40.0) -> GridSeabed:
    """A trapezoidal trench crossing the track at ``x0`` at ``cross_deg`` to it."""
    xa, ya = _axes(length, half_width, dx, dx)
    chi = math.radians(cross_deg)
    # distance from the canyon axis, which passes through (x0, 0) along (cos chi, sin chi)
    n = np.abs(-(xa[:, None] - x0) * math.sin(chi) + ya[None, :] * math.cos(chi))
    wall = depth / math.tan(math.radians(wall_deg))
    elev = -depth * np.clip((0.5 * floor_width + wall - n) / wall, 0.0, 1.0)
    return GridSeabed(xa, ya, BASE_DEPTH - elev, name=name, source=name)


def rough_hills_seabed(hills: Sequence[tuple], rms: float, corr_length: float, seed: int, length: float,
                       name: str, dx: float = 0.5, half_width: float = 40.0) -> GridSeabed:
    """Gaussian ``hills`` plus seeded roughness of RMS ``rms`` (m) and
    Gaussian correlation length ``corr_length`` (m)."""
    xa, ya = _axes(length, half_width, dx, dx)
    elev = hills_elevation(xa[:, None], ya[None, :], hills)
    if rms > 0.0:
        rng = np.random.Generator(np.random.PCG64(seed))
        noise = rng.standard_normal((xa.size, ya.size))
        kx = np.fft.fftfreq(xa.size, dx)[:, None]
        ky = np.fft.rfftfreq(ya.size, dx)[None, :]
        filt = np.exp(-2.0 * (math.pi * corr_length) ** 2 * (kx * kx + ky * ky))
        rough = np.fft.irfft2(np.fft.rfft2(noise) * filt, s=noise.shape)
        elev = elev + rough * (rms / float(np.std(rough)))
    return GridSeabed(xa, ya, BASE_DEPTH - elev, name=name, source=name)
