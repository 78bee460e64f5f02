"""Seabed models: analytic terrains, gridded bathymetry and the beam ray cast.

Frames and signs: x north, y east, z down (NED, the project's earth frame),
all lengths in metres. Every model returns the seabed *depth* below the sea
surface, positive down. Terrain *elevation* features (the paper's
Gaussians, eq 23) raise the seabed, so they are subtracted from a base
depth.

The package, one module per concern (each imports only those before it):

``base``
    :class:`Seabed` (the interface) and its ray cast
    :meth:`Seabed.ray_intersect`, used by the echo sounders;
    :class:`SeabedError`, :class:`SeabedOutOfBounds`.
``analytic``
    ``GaussianSeabed``, ``depth = base_depth − Σ h_n exp(−((x−x_n)² +
    (y−y_n)²) / (2 σ_n²))`` (eq 23; the paper's ``Cov`` is σ), with
    :data:`TABLE3` (the paper's Table 3 features) and
    :data:`TABLE3_BASE_DEPTH` (the base depth it omits); ``FlatSeabed``,
    ``PlaneSeabed`` (closed-form test cases).
``profile``
    ``Profile2D``, an along-track profile (depth depends on x only) for the
    speed and installation-angle studies; segments in
    :data:`PROFILE2D_SEGMENTS`.
``readers``, ``netcdf``, ``geo``
    Grid files to arrays: ESRI ASCII (``.asc``) and BAG (``.bag``);
    NetCDF (``.nc``, COARDS/CF); latitude/longitude to a local metric frame.
``nodata``
    Grids with holes (NODATA): the cells with data, the first hole on a
    track, the longest straight line inside the data, filling small holes.
``grid``
    ``GridSeabed``, a regular grid with bilinear interpolation and an exact
    ray cast (cell walk), built from those arrays.
``writer``
    :func:`save_esri_ascii`.
``random_terrain``
    :func:`random_gaussian_seabed`, a seeded random ``GaussianSeabed``
    (terrain string ``random7:<seed>``, the Monte Carlo study's seabeds):
    heights, widths and positions from :data:`RANDOM_RANGES`, ranges around
    Table 3's.
``track``
    :func:`steep_climbs`, :func:`track_slopes`: the seabed's slope along a
    planned straight track, and where it climbs faster than a limit.
``registry``
    :func:`load_seabed` turns the SounderArray's ``terrain`` string into one
    of these (:data:`BUILTIN_SEABEDS`, :func:`parse_random_spec`).

Everything public is importable from ``components.seabed`` itself. See
``docs/seabed_and_sounders.md`` for the ray cast and its guarantees.
"""
from .base import RAY_TOLERANCE, Seabed, SeabedError, SeabedNoData, SeabedOutOfBounds
from .analytic import (FLAT_DEPTH, TABLE3, TABLE3_BASE_DEPTH, FlatSeabed, GaussianFeature,
                       GaussianSeabed, PlaneSeabed)
from .profile import (PROFILE2D_BASE_DEPTH, PROFILE2D_CORNERS, PROFILE2D_LENGTH, PROFILE2D_SEGMENTS,
                      PROFILE2D_STEPS, Profile2D, ProfileCorner, ProfileSegment, ProfileStep)
from .geo import local_metric_axes
from .readers import GridData
from .grid import GridSeabed
from .nodata import FillReport, first_nodata_on_segment, longest_valid_line
from .writer import save_esri_ascii
from .random_terrain import RANDOM_MAX_FEATURES, RANDOM_RANGES, RandomRanges, random_gaussian_seabed
from .registry import BUILTIN_SEABEDS, load_seabed, parse_random_spec

__all__ = [
    "SeabedError", "SeabedOutOfBounds", "SeabedNoData", "FillReport", "first_nodata_on_segment",
    "longest_valid_line", "Seabed", "GaussianFeature",
    "GaussianSeabed", "TABLE3", "TABLE3_BASE_DEPTH", "ProfileSegment",
    "ProfileCorner", "ProfileStep", "Profile2D", "PROFILE2D_LENGTH",
    "PROFILE2D_BASE_DEPTH", "PROFILE2D_SEGMENTS", "PROFILE2D_CORNERS",
    "PROFILE2D_STEPS", "FlatSeabed", "PlaneSeabed", "GridSeabed",
    "save_esri_ascii", "load_seabed", "BUILTIN_SEABEDS", "FLAT_DEPTH",
    "RAY_TOLERANCE", "RandomRanges", "RANDOM_RANGES", "random_gaussian_seabed",
    "parse_random_spec", "RANDOM_MAX_FEATURES", "local_metric_axes", "GridData",
]
