"""Terrain strings to seabeds: the built-in names, ``random<n>:<seed>`` and grid files.

:func:`load_seabed` is what the SounderArray's ``terrain`` parameter, the
command line and the studies call: a built-in name (:data:`BUILTIN_SEABEDS`),
a seeded random seabed (:func:`parse_random_spec`) or a path to an ESRI
ASCII (``.asc``, optionally ``#depth`` / ``#elevation``), NetCDF (``.nc``)
or BAG (``.bag``) grid, searched in the current directory and the given
folders. A grid file is read once per process (:mod:`components.seabed.shared`).
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Iterable

from .analytic import FLAT_DEPTH, TABLE3, TABLE3_BASE_DEPTH, FlatSeabed, GaussianSeabed
from .base import Seabed, SeabedError
from .grid import GridSeabed
from .profile import Profile2D
from .random_terrain import RANDOM_MAX_FEATURES, random_gaussian_seabed
from .netcdf import read_netcdf
from .readers import VALUE_CONVENTIONS, read_bag, read_esri_ascii
from .shared import shared_grid

__all__ = ["BUILTIN_SEABEDS", "parse_random_spec", "load_seabed"]


def _table3() -> Seabed:
    return GaussianSeabed(TABLE3_BASE_DEPTH, TABLE3, name="table3")


def _profile2d() -> Seabed:
    return Profile2D()


def _flat() -> Seabed:
    return FlatSeabed(FLAT_DEPTH, name="flat")


#: Built-in terrain names accepted by :func:`load_seabed`.
BUILTIN_SEABEDS = {"table3": _table3, "profile2d": _profile2d, "flat": _flat}

#: grid formats that state their own sign convention: suffix -> (reader, why no '#' suffix)
_SIGNED_FORMATS = {
    ".nc": (read_netcdf, "NetCDF files state their sign by variable name"),
    ".bag": (read_bag, "BAG elevations are positive up by definition"),
}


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


def _fragment(spec: str, key: str):
    """``(path, values, fill)`` of ``path[#item,...]``: ``depth``/``elevation``
    (None when not given) and ``fill=M`` (holes up to M m across filled; None)."""
    if "#" not in key:
        return key, None, None
    key, frag = key.rsplit("#", 1)
    values = fill = None
    for item in (t.strip() for t in frag.split(",")):
        name, eq, val = item.partition("=")
        if not eq and name.lower() in VALUE_CONVENTIONS and values is None:
            values = name.lower()
        elif eq and name.strip().lower() == "fill" and fill is None:
            try:
                fill = float(val)
            except ValueError:
                fill = math.nan
            if not (math.isfinite(fill) and fill > 0):
                raise SeabedError(f"terrain {spec!r}: '#fill={val}' must be a width in metres > 0")
        else:
            raise SeabedError(f"terrain {spec!r}: suffix '#{frag}' must be '#depth' or '#elevation' "
                              "and/or 'fill=M' (e.g. grid.asc#depth,fill=5)")
    return key, values, fill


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
        values (default ``#elevation``: depth = −value). Any grid path may
        end in ``#fill=M`` (after the sign: ``#depth,fill=M``): NODATA holes
        up to M metres across are interpolated
        (:func:`components.seabed.nodata.fill_holes`).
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
    key, values, fill = _fragment(spec, key)
    fragment = values is not None
    values = values or "elevation"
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
        return shared_grid(found, (values, fill),
                           lambda: GridSeabed.from_data(read_esri_ascii(found, values), fill), GridSeabed)
    if suffix in _SIGNED_FORMATS:
        reader, sign = _SIGNED_FORMATS[suffix]
        if fragment:
            raise SeabedError(f"terrain {spec!r}: '#{values}' applies to .asc files; {sign}")
        return shared_grid(found, (fill,), lambda: GridSeabed.from_data(reader(found), fill), GridSeabed)
    raise SeabedError(f"terrain {spec!r}: unsupported file type {suffix or '(none)'!r}; "
                      "expected .asc (ESRI ASCII), .nc (NetCDF) or .bag (BAG)")
