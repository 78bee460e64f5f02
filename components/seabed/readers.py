"""Gridded bathymetry files to plain arrays: ESRI ASCII and BAG, and what the readers share.

Each reader returns a :class:`GridData` (north and east node coordinates in
metres, depth positive down, a name and the source for messages) that
:class:`components.seabed.grid.GridSeabed` is built from; the NetCDF reader
is :mod:`components.seabed.netcdf`. Shared here: the refusal of a grid whose
values, read with the sign convention they are marked with, would put the
seabed above the sea surface (:func:`check_sign`), opening an HDF5 file with
one-line errors (:func:`open_hdf5`), and reading a text file
(:func:`read_text`). :func:`check_values` checks the name of a sign
convention (``"elevation"``: positive up, ``"depth"``: positive down).
"""
from __future__ import annotations

import importlib
from pathlib import Path
from typing import NamedTuple, Optional, Tuple

import numpy as np

from .base import SeabedError

__all__ = ["GridData", "VALUE_CONVENTIONS", "check_values", "check_sign", "read_text", "open_hdf5",
           "read_esri_ascii", "read_bag"]

#: sign conventions of gridded values: heights (positive up) or depths (positive down)
VALUE_CONVENTIONS = ("elevation", "depth")


class GridData(NamedTuple):
    """What a reader returns: a grid in the project's frame, not yet checked."""

    north: np.ndarray           #: x node coordinates (m)
    east: np.ndarray            #: y node coordinates (m)
    depth: np.ndarray           #: depth[i, j] at (north[i], east[j]) (m, positive down)
    name: str                   #: the file stem
    source: str                 #: the file name, for messages
    geographic_origin: Optional[Tuple[float, float]] = None   #: (lat0, lon0) of a projected grid


def check_values(path, values: str) -> None:
    """:class:`SeabedError` unless ``values`` names a sign convention."""
    if values not in VALUE_CONVENTIONS:
        raise SeabedError(f"{path}: values={values!r} must be 'elevation' or 'depth'")


def check_sign(depth, source: str, marked_as: str, how_to_mark: str, how_to_unmark: str) -> None:
    """Refuse a grid whose values, read with the sign they are marked with,
    put most of the seabed above the sea surface (median of the finite
    cells below zero).

    The median is below zero only if at least half the finite cells are
    (``ceil(n / 2)`` of ``n``), so the cells are first counted in blocks of
    rows, with no copy; only a grid with that many negative cells has its
    median computed (from a copy of its finite cells)."""
    d = np.asarray(depth)
    if d.dtype not in (np.float32, np.float64):
        d = d.astype(float)
    n_fin, n_neg = _count_finite_negative(d)
    if not n_fin or n_neg < (n_fin + 1) // 2:
        return
    fin = d[np.isfinite(d)]          # a copy in the grid's own type (float32 stays float32)
    med = _median(fin)
    if med < 0.0:
        n = n_neg
        if marked_as == "elevation":
            raise SeabedError(f"{source}: read as elevations (positive up), {n} of {fin.size} cells put the "
                              f"seabed above the sea surface (median {-med:+g} m): the values look like "
                              f"depths; mark them as depths ({how_to_mark})")
        raise SeabedError(f"{source}: read as depths (positive down), {n} of {fin.size} cells put the "
                          f"seabed above the sea surface (median {med:g} m): the values look like "
                          f"elevations; mark them as elevations ({how_to_unmark})")


def _count_finite_negative(d: np.ndarray) -> Tuple[int, int]:
    """(finite cells, finite cells below zero), counted in blocks of rows."""
    flat = d.reshape(d.shape[0], -1) if d.ndim > 1 else d.reshape(1, -1)
    step = max(1, (1 << 22) // max(1, flat.shape[1]))
    n_fin = n_neg = 0
    for i in range(0, flat.shape[0], step):
        b = flat[i:i + step]
        fin = np.isfinite(b)
        n_fin += int(np.count_nonzero(fin))
        n_neg += int(np.count_nonzero((b < 0.0) & fin))
    return n_fin, n_neg


def _median(values: np.ndarray) -> float:
    """``np.median`` of the values as doubles, to the last bit, partitioning
    ``values`` in place (no float64 copy of a float32 grid): the middle value,
    or the mean in double of the two middle values."""
    n = values.size
    k = n // 2
    values.partition(k if n % 2 else [k - 1, k])
    if n % 2:
        return float(values[k])
    return float(np.mean(np.array([values[k - 1], values[k]], dtype=float)))


def read_text(path, what: str) -> str:
    """The ASCII text of a file; :class:`SeabedError` naming ``what`` if it is
    missing or unreadable."""
    p = Path(path)
    if not p.exists():
        raise SeabedError(f"{path}: {what} file not found")
    try:
        return p.read_text(encoding="ascii", errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise SeabedError(f"{path}: cannot read {what} ({type(exc).__name__}: "
                          f"{exc})".replace("\n", " ")) from None


def open_hdf5(path, what: str, package: str):
    """``<package>.File(path, "r")`` (``package`` is ``"h5py"`` or
    ``"h5netcdf"``); :class:`SeabedError` when the file is missing, the
    package is not installed or the file cannot be read."""
    p = Path(path)
    if not p.is_file():
        raise SeabedError(f"{path}: {what} file not found")
    try:
        module = importlib.import_module(package)
    except ImportError as exc:          # pragma: no cover - dependency
        raise SeabedError(f"{path}: reading {what} needs {package} ({exc})") from None
    try:
        return module.File(str(p), "r")
    except ImportError as exc:          # h5netcdf >= 1.5 makes h5py optional
        raise SeabedError(f"{path}: reading {what} needs the h5py package "
                          f"({exc})") from None
    except Exception as exc:  # noqa: BLE001 - h5py raises OSError subclasses and more
        raise SeabedError(f"{path}: cannot read {what} file ({type(exc).__name__}: "
                          f"{exc})".replace("\n", " ")) from None


def _is_number(tok: str) -> bool:
    try:
        float(tok)
    except ValueError:
        return False
    return True


def read_esri_ascii(path, values: str = "elevation") -> GridData:
    """Read an ESRI ASCII grid (``.asc``).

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
    check_values(path, values)
    lines = read_text(path, "ESRI ASCII grid").splitlines()
    header, first_data_line = _esri_header(path, lines)
    nrows, ncols, east0, north0, d_east, d_north, nodata = _esri_geometry(path, header)
    grid = _esri_values(path, lines[first_data_line:], nrows, ncols, nodata)
    depth = grid[::-1, :]                       # rows south -> north
    if values == "elevation":
        depth = -depth
    check_sign(depth, str(path), values, f"append '#depth' to the file name: {Path(path).name}#depth",
               f"drop the '#depth' suffix of {Path(path).name}")
    north = north0 + d_north * np.arange(nrows)
    east = east0 + d_east * np.arange(ncols)
    return GridData(north, east, depth, Path(path).stem, str(path))


def _esri_header(path, lines) -> Tuple[dict, int]:
    """The header's ``key value`` pairs (keys lower-cased) and the index of
    the first data line (the first line that opens with a number)."""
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
    return header, n


def _header_number(path, header: dict, key: str, conv=float):
    """``conv`` of a header value; :class:`SeabedError` if missing or not a number."""
    if key not in header:
        raise SeabedError(f"{path}: ESRI ASCII header lacks '{key}'")
    try:
        return conv(header[key])
    except ValueError:
        raise SeabedError(f"{path}: ESRI ASCII header {key}={header[key]!r} "
                          "is not a number") from None


def _esri_geometry(path, header: dict):
    """``(nrows, ncols, east0, north0, d_east, d_north, nodata)`` of the
    header: the size, the lower-left cell centre (m; the format's x is east,
    its y north), the cell sizes (m) and the NODATA value (or None)."""
    ncols = _header_number(path, header, "ncols", int)
    nrows = _header_number(path, header, "nrows", int)
    if "cellsize" in header:
        d_east = d_north = _header_number(path, header, "cellsize")
    elif "dx" in header and "dy" in header:
        d_east, d_north = _header_number(path, header, "dx"), _header_number(path, header, "dy")
    else:
        raise SeabedError(f"{path}: ESRI ASCII header lacks 'cellsize'")
    if not (d_east > 0 and d_north > 0):
        raise SeabedError(f"{path}: ESRI ASCII cell size must be > 0")
    if "xllcenter" in header:
        east0 = _header_number(path, header, "xllcenter")
    else:
        east0 = _header_number(path, header, "xllcorner") + 0.5 * d_east
    if "yllcenter" in header:
        north0 = _header_number(path, header, "yllcenter")
    else:
        north0 = _header_number(path, header, "yllcorner") + 0.5 * d_north
    nodata = _header_number(path, header, "nodata_value") if "nodata_value" in header else None
    return nrows, ncols, east0, north0, d_east, d_north, nodata


def _esri_values(path, data_lines, nrows: int, ncols: int, nodata) -> np.ndarray:
    """The values as an ``(nrows, ncols)`` array in file order (north row
    first), NODATA as NaN; :class:`SeabedError` if not numeric or not
    ``nrows × ncols`` values."""
    try:
        data = np.array(" ".join(data_lines).split(), dtype=float)
    except ValueError as exc:
        raise SeabedError(f"{path}: ESRI ASCII data is not numeric ({exc})") from None
    if data.size != nrows * ncols:
        raise SeabedError(f"{path}: ESRI ASCII grid declares {nrows} x {ncols} = "
                          f"{nrows * ncols} values but holds {data.size}")
    grid = data.reshape(nrows, ncols)
    if nodata is not None:
        grid[grid == nodata] = np.nan
    return grid


def read_bag(path) -> GridData:
    """Read a Bathymetric Attributed Grid (BAG 1.x / 2.x, HDF5) with h5py.

    Reads ``BAG_root/elevation`` (metres, positive up; the BAG no-data
    value 1000000 becomes NaN, an error) and the grid geometry from the
    ISO 19115 metadata in ``BAG_root/metadata``: the corner points
    (``gmd:cornerPoints``, the south-west and north-east node, easting
    then northing in the file's projected coordinate system, usually
    UTM). Row 0 of the elevation array is the southernmost row. The
    frame is the file's own: ``x`` = northing, ``y`` = easting (m).
    """
    with open_hdf5(path, "BAG", "h5py") as f:
        if "BAG_root/elevation" not in f:
            raise SeabedError(f"{path}: not a BAG file (no BAG_root/elevation dataset)")
        raw = f["BAG_root/elevation"][...]      # float32 (the BAG standard's type) stays float32
        elev = raw if isinstance(raw, np.ndarray) and raw.dtype == np.float32 else np.array(raw, dtype=float)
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
    elev[elev >= 1.0e6 - 1.0] = np.nan       # BAG no-data value (999999 is a float32: the same cells)
    depth = np.negative(elev, out=elev)
    check_sign(depth, str(path), "elevation", "BAG elevations are positive up by definition; "
               "the file was written with the wrong sign", "")
    north = np.linspace(n0, n1, nrows)
    east = np.linspace(e0, e1, ncols)
    return GridData(north, east, depth, Path(path).stem, str(path))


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
