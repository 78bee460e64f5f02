"""Grids with holes (components/seabed/nodata.py and the grid's NODATA handling):
the longest straight line inside the data against a brute force, the first
hole on a segment, the ray cast reaching NODATA, and the harmonic fill."""
import itertools
import math

import numpy as np
import pytest

from components.seabed import GridSeabed, SeabedError, SeabedNoData, load_seabed, save_esri_ascii
from components.seabed.nodata import fill_holes, first_nodata_on_segment, longest_valid_line


def _inside_by_sampling(grid, p, q, per_m: float = 200.0) -> bool:
    """Independent check: the depth is finite at dense samples along p -> q."""
    n = int(math.dist(p, q) * per_m) + 2
    t = np.linspace(0.0, 1.0, n)
    return bool(np.isfinite(grid.depth_or_nan(p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))).all())


def _small_grid():
    """14 x 12 nodes (1 m north, 1.5 m east): a hole in the middle, and NODATA
    outside a swath (the south-east and north-west corners)."""
    x, y = np.arange(14.0), 1.5 * np.arange(12.0)
    X, Y = np.meshgrid(x, y / 1.5, indexing="ij")
    d = 40.0 + 0.1 * X + 0.05 * Y
    d[(X - 6.5) ** 2 + (Y - 5.5) ** 2 < 2.5 ** 2] = np.nan        # the hole
    d[X - Y > 6] = np.nan                                          # outside the swath
    d[Y - X > 7] = np.nan
    return GridSeabed(x, y, d, name="small")


def test_longest_line_matches_a_brute_force_over_all_cell_centres():
    g = _small_grid()
    p, q = longest_valid_line(g)
    length = math.dist(p, q)
    assert _inside_by_sampling(g, p, q)
    ci, cj = np.nonzero(g.valid_cells)
    centres = list(zip(g.x[0] + (ci + 0.5) * g.dx, g.y[0] + (cj + 0.5) * g.dy))
    brute = max((math.dist(a, b) for a, b in itertools.combinations(centres, 2)
                 if math.dist(a, b) > length - 2.0 and _inside_by_sampling(g, a, b)), default=0.0)
    # the brute force may take a line that only grazes a NODATA cell's corner, which the exact walk refuses
    assert brute - math.hypot(g.dx, g.dy) <= length <= brute + 1e-9
    assert length > 15.0          # along the swath beside the hole (15.5 m; the grid diagonal is 22 m)


def test_longest_line_on_a_diagonal_swath_runs_along_it():
    x = y = np.arange(0.0, 301.0, 5.0)
    X, Y = np.meshgrid(x, y, indexing="ij")
    d = np.where(np.abs(X - Y) <= 40.0, 60.0, np.nan)
    g = GridSeabed(x, y, d)
    p, q = longest_valid_line(g)
    assert math.dist(p, q) >= 300 * math.sqrt(2) - 2 * math.hypot(5, 5)    # corner cell centre to corner cell centre
    assert abs(abs(math.atan2(q[1] - p[1], q[0] - p[0])) - math.pi / 4) < 0.15   # along the swath, not across
    assert first_nodata_on_segment(g, p, q) is None


def test_first_nodata_on_a_segment_is_exact():
    x, y = np.arange(11.0), np.arange(11.0)
    d = np.full((11, 11), 50.0)
    d[6, 5] = np.nan                       # cells (5..6, 4..5) and (5..6, 5..6) have no data ... and two more
    g = GridSeabed(x, y, d)
    hit = first_nodata_on_segment(g, (0.5, 5.2), (9.5, 5.2))     # north along y = 5.2
    assert hit.x == pytest.approx(5.0) and hit.y == pytest.approx(5.2)
    assert hit.distance_m == pytest.approx(4.5) and (hit.cell_x, hit.cell_y) == (5.5, 5.5)
    assert first_nodata_on_segment(g, (0.5, 3.9), (9.5, 3.9)) is None      # passes beside the hole
    assert first_nodata_on_segment(g, (9.5, 8.0), (0.5, 6.5)) is None
    hit = first_nodata_on_segment(g, (9.5, 5.5), (0.5, 5.5))     # south: enters at x = 7
    assert hit.x == pytest.approx(7.0) and hit.distance_m == pytest.approx(2.5)
    assert first_nodata_on_segment(GridSeabed(x, y, np.ones((11, 11))), (0, 0), (10, 10)) is None


def test_a_beam_reaching_nodata_raises_and_the_hole_free_ray_cast_is_unchanged():
    x, y = np.arange(0.0, 101.0, 2.0), np.arange(0.0, 41.0, 2.0)
    X, Y = np.meshgrid(x, y, indexing="ij")
    d = 60.0 + 0.05 * X + 0.02 * Y
    clean = GridSeabed(x, y, d)
    holed = d.copy()
    holed[(X > 70) & (X < 80)] = np.nan                       # a strip across the track, ahead of the vehicle
    g = GridSeabed(x, y, holed)
    e = (math.cos(math.radians(30)), 0.0, math.sin(math.radians(30)))     # 30° below the horizontal, north
    with pytest.raises(SeabedNoData, match=r"NODATA \(no survey data\) at \(x=70.00, y=20.00\) m"):
        g.ray_intersect(50.0, 20.0, 40.0, *e, 100.0)
    s_clean = clean.ray_intersect(10.0, 20.0, 40.0, *e, 100.0)            # before the strip: same hit
    assert g.ray_intersect(10.0, 20.0, 40.0, *e, 100.0) == pytest.approx(s_clean, abs=1e-9)
    with pytest.raises(SeabedNoData, match=r"point \(x=75.00, y=20.00\) m is over NODATA"):
        g.depth_and_gradient(75.0, 20.0)


def test_harmonic_fill_is_exact_on_a_plane_and_fills_only_holes_narrow_enough():
    x, y = 2.0 * np.arange(40.0), 3.0 * np.arange(30.0)
    X, Y = np.meshgrid(x, y, indexing="ij")
    plane = 50.0 + 0.3 * X - 0.1 * Y
    d = plane.copy()
    small = (np.abs(X - 20) <= 2) & (np.abs(Y - 30) <= 3)          # 3 x 3 nodes: 2 * 4 m to data = 8 m across
    wide = (X - 56) ** 2 + (Y - 54) ** 2 <= 12 ** 2
    edge = (X <= 4) & (Y >= 60)                                    # NODATA at the grid's edge: not a hole
    d[small | wide | edge] = np.nan
    filled, rep = fill_holes(x, y, d, 8.0)
    assert rep.filled_nodes == int(small.sum()) == 9 and len(rep.holes) == 1
    assert rep.holes[0].across_m == pytest.approx(8.0)
    assert (rep.holes[0].x, rep.holes[0].y) == pytest.approx((20.0, 30.0))
    np.testing.assert_allclose(filled[small], plane[small], atol=1e-8)     # a plane is harmonic
    assert np.isnan(filled[wide | edge]).all() and rep.remaining_nodes == int((wide | edge).sum())
    assert rep.remaining_holes == 2
    np.testing.assert_array_equal(filled[~(small | wide | edge)], d[~(small | wide | edge)])


def test_harmonic_fill_stays_within_the_border_values():
    x = y = np.arange(30.0)
    rng = np.random.default_rng(3)
    d = 50.0 + rng.normal(0.0, 2.0, (30, 30))
    hole = np.zeros((30, 30), bool)
    hole[10:20, 12:16] = True
    d[hole] = np.nan
    filled, rep = fill_holes(x, y, d, 10.0)
    rim = np.zeros_like(hole)
    rim[9:21, 11:17] = True
    rim &= ~hole
    assert rep.filled_nodes == 40
    assert d[rim].min() <= filled[hole].min() and filled[hole].max() <= d[rim].max()   # maximum principle


def test_terrain_string_fill_and_its_errors(tmp_path):
    x, y = np.arange(0.0, 50.0, 1.0), np.arange(0.0, 40.0, 1.0)
    d = np.full((50, 40), 30.0)
    d[20:22, 20] = np.nan
    p = tmp_path / "g.asc"
    save_esri_ascii(p, x, y, d, values="depth")
    g = load_seabed(f"{p}#depth,fill=5")
    assert g.nodata_nodes == 0 and g.nodata_fill.filled_nodes == 2 and g.depth(20.5, 20.0) == pytest.approx(30.0)
    assert load_seabed(f"{p}#depth").nodata_nodes == 2
    for bad in ("#depth,fill=0", "#fill=-1", "#depth,fill=abc", "#depth,fill=nan"):
        with pytest.raises(SeabedError, match="must be a width in metres > 0"):
            load_seabed(f"{p}{bad}")
    with pytest.raises(SeabedError, match="'#depth' or '#elevation' and/or 'fill=M'"):
        load_seabed(f"{p}#depth,sideways")
