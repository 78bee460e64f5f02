"""The seabed fit's adaptive window (E1w, components/extractor/window.py; the
Python source here, the compiled copy against it in test_compiled.py).

Points are laid out in the fit's own tables (as components/extractor/fit.py
leaves them for a ping), on seabeds whose shape is known in closed form: a
quadratic (the full window is unbiased: it stays), a short sinusoid (the
full window's quadratic is biased: a smaller one is chosen), pure noise
(the largest window); the chosen coefficients against an independent
numpy solution of the same weighted, ridge-held least squares."""
from __future__ import annotations

import math
from array import array

import numpy as np
import pytest

from tfcosim_physics.extractor import ExtractorParams, TerrainExtractor
from tfcosim_physics.extractor import window as W
from tfcosim_physics.extractor.estimator import CAPACITY, RIDGE_CROSS, RIDGE_CURVATURE, RIDGE_SLOPE, S_SCALE
from tfcosim_physics.extractor.fit import SeabedEstimator
from tfcosim_physics.seabed import Seabed
from tfcosim_physics.sounders import SounderArray, SounderParams

N = 2 * CAPACITY
P_ = ExtractorParams(method=1)          # fit_behind 15 m, fit_ahead 25 m


def tables(s, z, w=None, g=None, c=None):
    """The point table A and work table P of fit.py for points ``s`` (along
    track), depths ``z``, weights ``w`` (E2), geometry weights ``g``, across ``c``."""
    m = len(s)
    w = np.ones(m) if w is None else w
    g = np.ones(m) if g is None else g
    c = np.zeros(m) if c is None else c
    w = np.where((s >= -P_.fit_behind) & (s <= P_.fit_ahead), w, -1.0)   # fit.py: -1 outside the window
    A, P = array("d", bytes(8 * 7 * N)), array("d", bytes(8 * 4 * N))
    for i in range(m):
        P[i], P[2 * CAPACITY + i], P[4 * CAPACITY + i] = s[i], c[i], w[i]
        A[4 * CAPACITY + i], A[12 * CAPACITY + i] = z[i], g[i]
    return A, P, array("d", bytes(8 * 20))


def choose(s, z, pings=int(W.SIGMA_PINGS), **kw):
    """(window after the choice, ok, b0..b3 of the full window, M); the same
    points seen on ``pings`` pings before (the noise estimate pooled over them)."""
    win = W.AdaptiveWindow(P_)
    A, P, M = tables(s, z, **kw)
    for _ in range(pings):
        win.fit(A, P, M, 0, len(s))
        win.new_ping()
    out = win.fit(A, P, M, 0, len(s))
    return win, out, M


def by_numpy(s, z, w, c, h):
    """The fit of the window of scale ``h``: ``B = (1, s / (h S_SCALE), (.)^2, c)``
    over the points inside it, weights ``w``, the ridge terms of solve_e1
    (relative to sum w) in these coordinates; ``(a0, a1, a2)`` in metres."""
    inside = (s >= -P_.fit_behind * h) & (s <= P_.fit_ahead * h)
    s, z, w, c = s[inside], z[inside], w[inside], c[inside]
    b = s / (h * S_SCALE)
    B = np.column_stack([np.ones_like(b), b, b * b, c])
    M = (B * w[:, None]).T @ B
    M += np.diag([0.0, RIDGE_SLOPE, RIDGE_CURVATURE, RIDGE_CROSS]) * w.sum()
    x = np.linalg.solve(M, (B * w[:, None]).T @ z)
    return x[0], x[1] / (h * S_SCALE), x[2] / (h * S_SCALE) ** 2


def grid(rng=None, n=60):
    """Along-track positions over the full window (-15 .. 25 m), as three
    beams' hits spread over it."""
    s = np.linspace(-14.9, 24.9, n)
    return s if rng is None else np.sort(s + rng.uniform(-0.3, 0.3, n))


def test_a_quadratic_seabed_keeps_the_full_window():
    s = grid()
    z = 100.0 + 0.1 * s + 0.004 * s ** 2           # what (E1) models exactly
    win, (ok, b0, b1, b2, b3), _ = choose(s, z)
    assert ok and win.scale == 1.0
    # the seabed's own coefficients, up to what the curvature's ridge term holds back
    assert (win.a0, win.a1, win.a2) == pytest.approx(by_numpy(s, z, np.ones_like(s), 0 * s, 1.0), rel=1e-9)
    assert (win.a0, win.a1, win.a2) == pytest.approx((100.0, 0.1, 0.004), abs=0.01)
    assert win.sigma == W.SIGMA_FLOOR                # residuals ~0: the floor


@pytest.mark.parametrize("wavelength", [30.0, 40.0, 60.0])
def test_a_short_sinusoid_shrinks_the_window_and_follows_it_better(wavelength):
    s = grid()
    k = 2 * math.pi / wavelength
    for phase in np.linspace(0.0, 2 * math.pi, 8, endpoint=False):
        z = 100.0 + 2.0 * np.cos(k * s + phase)
        win, (ok, b0, *_), _ = choose(s, z)
        true0, true1 = 100.0 + 2.0 * math.cos(phase), -2.0 * k * math.sin(phase)
        full_err = abs(b0 - true0)                   # the full window's depth under the vehicle
        assert ok and win.scale < 1.0
        # the chosen window's depth and slope are closer to the seabed's than the full window's
        assert abs(win.a0 - true0) <= max(full_err, 0.02)
        assert abs(win.a0 - true0) < 0.35 and abs(win.a1 - true1) < 0.12


def test_pure_noise_keeps_the_largest_window():
    # sigma 0.5 m on a flat seabed, half the points dropped: no window is
    # biased, so the intervals of nested windows intersect unless a noise draw
    # parts them (each comparison: < 5 % at GAMMA = 2, two comparisons)
    rng = np.random.default_rng(3)
    chosen, sig = [], []
    for _ in range(200):
        s = grid(rng)
        keep = rng.random(len(s)) < 0.5
        s = s[keep]
        z = 100.0 + rng.normal(0.0, 0.5, len(s))
        win, (ok, *_), _ = choose(s, z)
        assert ok
        chosen.append(win.scale)
        sig.append(win.sigma)
    assert np.mean(np.array(chosen) == 1.0) >= 0.9
    assert np.median(sig) == pytest.approx(0.5, rel=0.2)     # the noise estimate


def test_the_noise_estimate_does_not_depend_on_the_weights_scale():
    # geometry weights g (precision relative to a vertical beam) and age factors:
    # sigma is the range noise of a vertical beam, whatever the weights' scale
    rng = np.random.default_rng(11)
    s = grid(rng, 90)
    g = rng.choice([1.0, 4.0], len(s))
    age = np.exp(-rng.uniform(0.0, 3.0, len(s)))
    z = 100.0 + rng.normal(0.0, 0.3, len(s)) / np.sqrt(g)
    sig = []
    for scale in (1.0, 7.0):
        win, _, _ = choose(s, z, w=scale * age * g, g=g)
        sig.append(win.sigma)
    assert sig[0] == pytest.approx(sig[1], rel=1e-9)
    assert sig[0] == pytest.approx(0.3, rel=0.3)


@pytest.mark.parametrize("wavelength", [30.0, 60.0])
def test_the_chosen_coefficients_are_the_weighted_least_squares_of_that_window(wavelength):
    rng = np.random.default_rng(int(wavelength))
    s = grid(rng, 80)
    w = np.exp(-rng.uniform(0.0, 2.0, len(s))) * rng.choice([1.0, 4.0], len(s))
    c = rng.uniform(-3.0, 3.0, len(s))
    z = 100.0 + 2.0 * np.cos(2 * math.pi * s / wavelength + 0.4) + 0.05 * c
    win, (ok, b0, b1, b2, b3), M = choose(s, z, w=w, c=c)
    assert ok
    a0, a1, a2 = by_numpy(s, z, w, c, win.scale)
    assert (win.a0, win.a1, win.a2) == pytest.approx((a0, a1, a2), rel=1e-9, abs=1e-9)
    f0, f1, f2 = by_numpy(s, z, w, c, 1.0)              # the full window's, in the fit's scaled coordinates
    assert (b0, b1 / S_SCALE, b2 / S_SCALE ** 2) == pytest.approx((f0, f1, f2), rel=1e-9, abs=1e-9)
    inside = (s >= -P_.fit_behind) & (s <= P_.fit_ahead)
    assert M[10] == pytest.approx(w[inside].sum(), rel=1e-12)   # its normal matrix, for the gate (E3)


def test_until_the_noise_is_pooled_over_its_pings_the_full_window_stays():
    # a short sinusoid that shrinks the window once sigma is known: on the first
    # SIGMA_PINGS pings (sigma from 8 degrees of freedom, 25 % scatter) the full one
    s = grid()
    z = 100.0 + 2.0 * np.cos(2 * math.pi * s / 30.0)
    scales = [choose(s, z, pings=n)[0].scale for n in range(int(W.SIGMA_PINGS) + 1)]
    assert scales[:-1] == [1.0] * int(W.SIGMA_PINGS) and scales[-1] < 1.0


def test_a_window_without_support_takes_no_part():
    # a sinusoid but only 6 points in the smallest window (-6 .. 10 m): it is
    # skipped (4 coefficients from 6 points), the next one decides
    s = np.concatenate([np.linspace(-5.0, 9.0, 6), np.linspace(10.5, 24.9, 30), np.linspace(-14.9, -6.5, 20)])
    z = 100.0 + 2.0 * np.cos(2 * math.pi * s / 40.0)
    win, (ok, *_), _ = choose(np.sort(s), z[np.argsort(s)])
    assert ok and win.scale in (0.6, 1.0)


class Sinusoid(Seabed):
    """``depth = 100 - A cos(2 pi x / L)`` along north."""

    def __init__(self, amplitude=2.0, wavelength=40.0):
        self.name = "sinusoid"
        self.A, self.k = amplitude, 2 * math.pi / wavelength
        self.max_slope = amplitude * self.k
        self.max_curvature = amplitude * self.k ** 2

    def depth_and_gradient(self, x, y):
        return 100.0 - self.A * math.cos(self.k * x), self.A * self.k * math.sin(self.k * x), 0.0


def _fly_level(fit_window):
    """The extractor at 90 m depth, level, 2 m/s north over the sinusoid:
    its seabed depth and slope under the vehicle against the truth."""
    sb = Sinusoid()
    ext = TerrainExtractor(ExtractorParams(method=1, outlier_gate=3.0, preview=1, fit_window=fit_window))
    snd = SounderArray(SounderParams(), sb)
    e0, e1 = [], []
    for k in range(240):
        x = -40.0 + 1.0 * k
        r = snd.measure(x, 0.0, 90.0, 0.0, 0.0)
        out = ext.update(r.d1, r.d2, r.d3, r.valid1, r.valid2, r.valid3, 90.0, 0.0, 2.0, dt=0.5 if k else 0.0,
                         x=x, y=0.0)
        if k >= 40 and out.bottom_lock:
            d, dd, _ = sb.depth_and_gradient(x, 0.0)
            e0.append(out.z_seabed - d)
            e1.append(-out.seabed_slope - dd)
    return np.sqrt(np.mean(np.square(e0))), np.sqrt(np.mean(np.square(e1)))


def test_the_extractor_follows_a_short_sinusoid_closer_with_the_adaptive_window():
    full, adaptive = _fly_level(0), _fly_level(1)
    assert adaptive[0] < 0.5 * full[0]
    assert adaptive[1] < 0.5 * full[1]


def test_the_estimator_with_a_window_fits_the_full_window_alike():
    # the record of the fit (gate, envelopes, plausibility) stays the full window's
    fits = []
    for window in (None, W.AdaptiveWindow(P_)):
        est = SeabedEstimator(P_, window)
        r2 = np.random.default_rng(9)
        for ping in range(60):
            hits = [(i, 1.0 * ping + r2.uniform(-15, 25), r2.uniform(-2, 2), 100.0 + 2.0 * math.cos(0.2 * ping)
                     + r2.normal(0, 0.1), 1.2) for i in range(3)]
            est.gate(hits, 0.5 * ping)
        fits.append(est.update_fit(60.0, 0.0, 0.0, 30.0))
    a, b = fits
    assert (b.a0, b.a1, b.a2, b.a3, b.n) == pytest.approx((a.a0, a.a1, a.a2, a.a3, a.n), rel=1e-9, abs=1e-9)


def test_fit_window_must_be_0_or_1():
    with pytest.raises(ValueError):
        ExtractorParams(fit_window=2)
