"""The battery's seabed families hold the slopes and heights they claim,
measured on the grids (finite differences of the nodes and of the bilinear
surface), not from the generators' formulas."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tfcosim_physics.seabed import families as fam

L = 400.0


def along(sb, y=0.0, ds=0.05):
    """Elevation (m, up) along y = const and its slope, measured on the bilinear grid."""
    x = np.arange(sb.bounds[0], sb.bounds[1], ds)
    e = fam.BASE_DEPTH - sb.depth_array(x, np.full(x.size, y))
    return x, e, np.diff(e) / ds


@pytest.mark.parametrize("flank,height", [(5.0, 10.0), (15.0, 10.0), (25.0, 10.0), (30.0, 15.0)])
def test_ridge_has_its_flanks_and_height(flank, height):
    sb = fam.profile_seabed(lambda x: fam.ridge_elevation(x, 80.0, flank, height, 0.5), L, "r", dx=0.5)
    x, e, k = along(sb, y=13.0)
    t = math.tan(math.radians(flank))
    # the crest is a node: its height is a whole number of cells' rise, within half a cell's of H
    top = e.max()
    assert top == pytest.approx(height, abs=0.25 * t + 1e-9)
    assert (top / t / 0.5) == pytest.approx(round(top / t / 0.5), abs=1e-6)
    steep = np.degrees(np.arctan(np.abs(k)))
    assert steep.max() == pytest.approx(flank, abs=1e-6)
    # both flanks: rising, then falling, at the same angle, over height / tan(flank) each
    run = top / t
    assert np.count_nonzero(k > 0) * 0.05 == pytest.approx(run, abs=0.06)
    assert np.count_nonzero(k < 0) * 0.05 == pytest.approx(run, abs=0.06)
    assert e[x < 79.9].max() == 0.0 and e[x > 80.0 + 2 * run + 0.6].max() == 0.0


@pytest.mark.parametrize("a,lam", [(5.0, 60.0), (2.0, 40.0), (3.0, 30.0), (8.0, 150.0)])
def test_sinusoid_has_its_amplitude_and_steepest_slope(a, lam):
    sb = fam.profile_seabed(lambda x: fam.sinusoid_elevation(x, 80.0, a, lam, 2), L, "s")
    x, e, k = along(sb)
    assert e.max() - e.min() == pytest.approx(2 * a, rel=1e-3)
    want = math.degrees(math.atan(2 * math.pi * a / lam))
    assert math.degrees(math.atan(np.abs(k).max())) == pytest.approx(want, rel=0.01)
    assert np.count_nonzero(np.diff(np.sign(k[np.abs(k) > 1e-9])) < 0) == 2        # two crests


@pytest.mark.parametrize("rise", [1.0, 3.0, -4.0, 5.0])
def test_step_rises_by_its_height_within_one_cell(rise):
    sb = fam.profile_seabed(lambda x: fam.step_elevation(x, 120.0, rise, 0.5), L, "st")
    x, e, k = along(sb)
    assert np.abs(e[x < 120.0]).max() < 1e-12
    assert e[0] == 0.0 and e[-1] == pytest.approx(rise)
    moving = x[:-1][np.abs(k) > 1e-9]
    assert moving.min() >= 120.0 - 1e-9 and moving.max() <= 120.5 + 1e-9


@pytest.mark.parametrize("depth,wall,floor,cross", [(10.0, 30.0, 20.0, 45.0), (15.0, 45.0, 30.0, 60.0),
                                                   (6.0, 20.0, 8.0, 90.0)])
def test_canyon_walls_climb_at_the_crossing_angle(depth, wall, floor, cross):
    sb = fam.canyon_seabed(140.0, depth, wall, floor, cross, L, "c")
    x, e, k = along(sb, ds=0.02)
    assert e.min() == pytest.approx(-depth, abs=1e-9)
    want = math.degrees(math.atan(math.tan(math.radians(wall)) * math.sin(math.radians(cross))))
    # the bilinear grid between the wall's nodes: the steepest slope along the track
    # is the wall's apparent slope, to the grid's cell (0.5 m) across the oblique line
    assert math.degrees(math.atan(np.abs(k).max())) == pytest.approx(want, abs=2.5)
    mid = np.median(np.degrees(np.arctan(np.abs(k[np.abs(k) > 0.2 * np.abs(k).max()]))))
    assert mid == pytest.approx(want, abs=1.0)
    # the floor across the track is floor / sin(cross) long
    assert np.count_nonzero(e < -depth + 1e-6) * 0.02 == pytest.approx(floor / math.sin(math.radians(cross)),
                                                                        abs=1.0)


def test_rough_hills_roughness_has_its_rms_and_seed():
    hills = [(150.0, 0.0, 12.0, 30.0)]
    a = fam.rough_hills_seabed(hills, 0.5, 5.0, 7, L, "a")
    b = fam.rough_hills_seabed(hills, 0.5, 5.0, 7, L, "b")
    c = fam.rough_hills_seabed(hills, 0.5, 5.0, 8, L, "c")
    smooth = fam.rough_hills_seabed(hills, 0.0, 5.0, 7, L, "s")
    rough = smooth.depth_grid - a.depth_grid
    assert np.std(rough) == pytest.approx(0.5, rel=1e-9) and abs(np.mean(rough)) < 0.05
    assert np.array_equal(a.depth_grid, b.depth_grid) and not np.array_equal(a.depth_grid, c.depth_grid)
    # correlated over metres: neighbours 0.5 m apart nearly equal, 20 m apart unrelated
    r1 = np.corrcoef(rough[:-1].ravel(), rough[1:].ravel())[0, 1]
    r40 = np.corrcoef(rough[:-40].ravel(), rough[40:].ravel())[0, 1]
    assert r1 > 0.95 and abs(r40) < 0.1
    # the hill itself, sampled at its centre: height 12 m
    assert fam.BASE_DEPTH - smooth.depth(150.0, 0.0) == pytest.approx(12.0)
