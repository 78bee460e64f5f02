"""The compiled physics (components/_compiled.py, tfcosim/build/compile_physics.py):
the compiled copies of vehicle.eom, controller.law, seabed.gaussian_sum,
extractor.fit, extractor.window, extractor.kink and extractor.memory give the same numbers as their
Python sources
to the last bit, an
edited source never runs a stale copy, and TFCOSIM_PURE_PYTHON turns the
copies off."""
import importlib
import math
import random
import shutil
import sys
from pathlib import Path

import pytest

from tfcosim_physics import _compiled
from tfcosim_physics.controller import ControllerOutput, ControllerParams
from tfcosim_physics.vehicle import AuvDynamics, VehicleParams
from tfcosim.build import compile_physics

REASON = compile_physics.unavailable()
needs_compiler = pytest.mark.skipif(REASON is not None, reason=f"cannot compile here: {REASON}")


@pytest.fixture(scope="module")
def both():
    """name -> (Python module, compiled module)."""
    done = compile_physics.ensure_compiled()
    assert set(done) == set(_compiled.COMPILED_MODULES)
    out = {}
    for name in _compiled.COMPILED_MODULES:
        py = importlib.import_module(f"tfcosim_physics.{name}")
        c = _compiled.load("tfcosim_physics", name)
        assert py.COMPILED is False and c.COMPILED is True
        out[name] = (py, c)
    return out


@needs_compiler
def test_vehicle_derivatives_and_rk4_bit_identical(both):
    py, c = both["vehicle.eom"]
    p = VehicleParams()
    cp, cc = py.Coefficients(p), c.Coefficients(p)
    rng = random.Random(7)
    for _ in range(2000):
        s = (rng.uniform(-500, 500), rng.uniform(-500, 500), rng.uniform(0, 200), rng.uniform(-1.2, 1.2),
             rng.uniform(-4, 4), rng.uniform(-3, 3), rng.uniform(-1, 1), rng.uniform(-1, 1),
             rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5))
        ds, dr, tu = rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-2000, 2000)
        current = (rng.uniform(-1, 1), rng.uniform(-1, 1)) if rng.random() < 0.5 else (0.0, 0.0)
        cp.set_current(*current)
        cc.set_current(*current)
        assert c.derivatives(cc, *s[3:], ds, dr, tu) == py.derivatives(cp, *s[3:], ds, dr, tu)
        assert c.rk4(cc, s, 0.02, ds, dr, tu) == py.rk4(cp, s, 0.02, ds, dr, tu)
    s = (0.0, 0.0, 60.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0)
    assert c.advance(cc, s, 500, 0.004, 0.1, -0.05, 700.0) == py.advance(cp, s, 500, 0.004, 0.1, -0.05, 700.0)


@needs_compiler
def test_vehicle_compiled_is_what_auv_dynamics_runs(both, monkeypatch):
    fast = AuvDynamics()
    assert fast.compiled
    monkeypatch.setenv(_compiled.ENV_PURE, "1")
    slow = AuvDynamics()
    assert not slow.compiled
    for k in range(3000):
        ds = 0.3 * math.sin(0.01 * k)
        assert fast.step(0.02, ds, -ds, 600.0) == slow.step(0.02, ds, -ds, 600.0)


@needs_compiler
@pytest.mark.parametrize("opts", [
    {},                                                            # the paper's law, feed-forward on
    {"feedforward": 0},
    {"zd_extrapolate": 1},
    {"zd_extrapolate": 1, "tau_zd": 1.5},
    {"tau_zd": 0.8, "pullout_curvature_gain": 0.015},
])
def test_control_law_bit_identical(both, opts):
    py, c = both["controller.law"]
    p, v = ControllerParams(**opts), VehicleParams()
    a, b = py.Law(p, v, ControllerOutput), c.Law(p, v, ControllerOutput)
    rng = random.Random(11)
    z_d, rate = 60.0, 0.0
    for k in range(3000):
        if k % 25 == 0:                          # a 2 Hz command held between pings
            z_d, rate = rng.uniform(40, 80), rng.uniform(-1, 1)
        args = (z_d, rng.uniform(40, 80), rng.uniform(-0.6, 0.6), rng.uniform(-0.3, 0.3),
                rng.uniform(0.2, 3), rng.uniform(-0.5, 0.5), rng.uniform(-500, 500),
                rng.uniform(-500, 500), rng.uniform(-4, 4), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2),
                rate)
        out_a, out_b = a.update(*args, dt=0.02), b.update(*args, dt=0.02)
        assert type(out_b) is ControllerOutput
        assert out_a == out_b
        assert a.prefilter_state() == b.prefilter_state()
    with pytest.raises(ValueError, match=r"input theta=nan is not finite"):
        b.update(60.0, 60.0, math.nan, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@needs_compiler
def test_gaussian_sum_bit_identical(both):
    import copy

    from tfcosim_physics.seabed.analytic import TABLE3, TABLE3_BASE_DEPTH, GaussianSeabed
    py, c = both["seabed.gaussian_sum"]
    sb = GaussianSeabed(TABLE3_BASE_DEPTH, TABLE3)
    assert sb._depth_and_gradient is c.depth_and_gradient         # the seabed runs the compiled sum
    rng = random.Random(3)
    for _ in range(5000):
        x, y = rng.uniform(-600, 600), rng.uniform(-600, 600)
        assert c.depth(sb._terms, sb.base_depth, x, y) == py.depth(sb._terms, sb.base_depth, x, y)
        assert c.depth_and_gradient(sb._terms, sb.base_depth, x, y) == \
            py.depth_and_gradient(sb._terms, sb.base_depth, x, y)
    # the ray cast on it: the same ranges
    slow = copy.deepcopy(sb)                                      # FMU state snapshots deep-copy seabeds
    slow._depth, slow._depth_and_gradient = py.depth, py.depth_and_gradient
    hits = 0
    for _ in range(200):
        p = (rng.uniform(-400, 400), rng.uniform(-400, 400), rng.uniform(20, 80))
        d = (rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), 1.0)
        n = math.sqrt(d[0] ** 2 + d[1] ** 2 + 1.0)
        d = (d[0] / n, d[1] / n, d[2] / n)
        r = sb.ray_intersect(*p, *d, 200.0)
        assert r == slow.ray_intersect(*p, *d, 200.0)
        hits += r is not None
    assert hits > 150


def _estimator_pings(rng, n):
    """``n`` pings of three hits ``(i, X, Y, Z, phi)`` around a vehicle on a
    turning track over a tilted, curved seabed, with noise, spikes both ways
    (rejected, some confirmed: repeated changes), stretches of contradicting
    depths and missing returns: every branch of the gate, the fit, the Huber
    reweighting, the restart and the envelope."""
    x = y = 0.0
    psi = 0.3
    out = []
    for k in range(n):
        psi += rng.uniform(-0.05, 0.05)
        x += math.cos(psi)
        y += math.sin(psi)
        t = 0.5 * k
        hits = []
        for i, ahead in enumerate((20.0, 0.0, -15.0)):
            if rng.random() < 0.08:
                continue
            X = x + (ahead + rng.uniform(-3.0, 3.0)) * math.cos(psi) + rng.uniform(-2.0, 2.0)
            Y = y + (ahead + rng.uniform(-3.0, 3.0)) * math.sin(psi) + rng.uniform(-2.0, 2.0)
            Z = 80.0 + 0.08 * X - 0.03 * Y + 3.0 * math.sin(X / 40.0) + rng.gauss(0.0, 0.3)
            if rng.random() < 0.06:
                Z += rng.choice((-6.0, 5.0))                  # a spike, closer or farther
            if 150 <= k < 160 and i == 0:
                Z -= 4.0                                      # a real change: repeats, confirmed
            if k < 3 or 400 <= k < 403:
                Z -= 70.0 * (k % 2)                           # contradicting points: the memory restarts
            hits.append((i, X, Y, Z, rng.uniform(0.4, 2.7)))
        out.append((hits, x, y, psi, t, rng.uniform(0.05, 3.0)))
    return out


@needs_compiler
@pytest.mark.parametrize("opts", [
    {"outlier_gate": 3.0, "preview": 1},                          # the mission's
    {"outlier_gate": 0.0},                                        # no gate: every hit stored
    {"outlier_gate": 1.0, "outlier_confirm": 1, "fit_memory": 8.0, "fit_cross": 3.0},
])
def test_seabed_fit_bit_identical(both, opts):
    """The estimator's memory, gate (E3), fit (E1-E2) and envelope (E4):
    the compiled copy and the source on 600 pings (more points than the
    table holds), every result compared exactly."""
    from tfcosim_physics.extractor import ExtractorParams
    py, c = both["extractor.fit"]
    p = ExtractorParams(method=1, **opts)
    a, b = py.SeabedEstimator(p), c.SeabedEstimator(p)
    rng = random.Random(17)
    fits = envs = 0
    for hits, x, y, psi, t, u in _estimator_pings(rng, 600):
        assert a.gate(hits, t) == b.gate(hits, t)
        fa, fb = a.update_fit(x, y, psi, t), b.update_fit(x, y, psi, t)
        assert fa == fb
        if fa is not None:
            fits += 1
            ea, eb = a.envelope(t, u, fa.a1), b.envelope(t, u, fb.a1)
            assert ea == eb
            envs += ea is not None
        assert (a.rejected_outliers, a.restarts, a.stored) == (b.rejected_outliers, b.restarts, b.stored)
    assert fits > 500 and envs > 100 and a.restarts > 0
    if opts["outlier_gate"] > 0:
        assert a.rejected_outliers > 10
    for _ in range(2000):
        m = [rng.uniform(-2, 2) for _ in range(14)]
        m[0], m[4], m[7], m[9] = (abs(v) + 1.0 for v in (m[0], m[4], m[7], m[9]))
        assert py.solve_e1(*m) == c.solve_e1(*m)


@needs_compiler
def test_adaptive_window_bit_identical(both):
    """The fit's adaptive window (E1w): the same sums, coefficients, choice
    and noise estimate, compiled and source, on random tables."""
    from array import array

    from tfcosim_physics.extractor import ExtractorParams
    from tfcosim_physics.extractor.estimator import CAPACITY
    py, c = both["extractor.window"]
    p = ExtractorParams(method=1)
    rng = random.Random(13)
    a, b = py.AdaptiveWindow(p), c.AdaptiveWindow(p)
    scales = set()
    for _ in range(300):
        m = rng.randint(0, 120)
        A, P = array("d", bytes(8 * 14 * CAPACITY)), array("d", bytes(8 * 8 * CAPACITY))
        wl, amp, noise = rng.uniform(20.0, 200.0), rng.uniform(0.0, 5.0), rng.choice([0.0, 0.1, 0.5])
        for i in range(m):
            s = rng.uniform(-20.0, 30.0)
            P[i], P[2 * CAPACITY + i] = s, rng.uniform(-5.0, 5.0)
            P[4 * CAPACITY + i] = rng.uniform(0.0, 4.0) if -15.0 <= s <= 25.0 else -1.0
            A[4 * CAPACITY + i] = 90.0 + amp * math.cos(6.283 * s / wl) + rng.gauss(0.0, noise)
            A[12 * CAPACITY + i] = rng.choice([1.0, 4.0, 16.0])
        Ma, Mb = array("d", bytes(160)), array("d", bytes(160))
        assert a.fit(A, P, Ma, 0, m) == b.fit(A, P, Mb, 0, m)
        assert Ma == Mb
        assert (a.a0, a.a1, a.a2, a.scale, a.sigma) == (b.a0, b.a1, b.a2, b.scale, b.sigma)
        scales.add(a.scale)
        a.new_ping()
        b.new_ping()
    assert scales == {0.4, 0.6, 1.0}


@needs_compiler
def test_slope_break_bit_identical(both):
    """The slope-break test (E1k): the same choice, statistics and coefficients,
    compiled and source, on random tables of kinked and smooth seabeds."""
    from array import array

    from tfcosim_physics.extractor.estimator import CAPACITY
    from tfcosim_physics.extractor.normal_equations import solve_e1
    py, c = both["extractor.kink"]
    rng = random.Random(29)
    a, b = py.SlopeBreak(), c.SlopeBreak()
    found = 0
    for _ in range(300):
        m = rng.randint(0, 90)
        A, P, M = array("d", bytes(8 * 14 * CAPACITY)), array("d", bytes(8 * 8 * CAPACITY)), array("d", bytes(160))
        sk, p0, p1, noise = rng.uniform(-12.0, 0.0), rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), \
            rng.choice([0.0, 0.0, 0.1, 0.5])
        sums = [0.0] * 14
        for i in range(m):
            s, cr = rng.uniform(-15.0, 25.0), rng.uniform(-5.0, 5.0)
            w = rng.uniform(0.0, 2.0) if rng.random() < 0.9 else -1.0
            P[i], P[2 * CAPACITY + i], P[4 * CAPACITY + i] = s, cr, w
            z = 90.0 + (p1 * (s - sk) if s >= sk else p0 * (s - sk)) + rng.gauss(0.0, noise)
            A[4 * CAPACITY + i] = z
            if w >= 0.0:
                q = s / 10.0
                basis = (1.0, q, q * q, cr)
                k = 0
                for u in range(4):
                    for v in range(u, 4):
                        sums[k] += w * basis[u] * basis[v]
                        k += 1
                for u in range(4):
                    sums[10 + u] += w * basis[u] * z
        for k in range(10):
            M[10 + k] = sums[k]
        ok, b0, b1, b2, b3 = solve_e1(*sums)
        if not ok:
            continue
        assert a.find(A, P, M, 0, m, b0, b1, b2, b3) == b.find(A, P, M, 0, m, b0, b1, b2, b3)
        assert (a.found, a.a0, a.a1, a.a2, a.s_break, a.f_statistic, a.drops) == \
            (b.found, b.a0, b.a1, b.a2, b.s_break, b.f_statistic, b.drops)
        found += a.found
    assert 20 < found < 280


@needs_compiler
@pytest.mark.parametrize("fit_window,fit_break", [(0, 0), (1, 0), (0, 1)])
def test_the_compiled_estimator_is_what_the_extractor_runs_and_copies(both, monkeypatch, fit_window, fit_break):
    """The extractor with method = 1 on the Table 3 seabed (the fixed and the
    adaptive window): compiled and source give the same outputs ping for
    ping; a deep copy (an FMU state) of the compiled one continues exactly
    like it."""
    import copy

    from tfcosim_physics.extractor import ExtractorParams, TerrainExtractor
    from tfcosim_physics.seabed import load_seabed
    from tfcosim_physics.sounders import SounderArray, SounderParams
    p = ExtractorParams(method=1, outlier_gate=3.0, preview=1, preview_climb_deg=30.0, fit_margin=0.15,
                        fit_window=fit_window, fit_break=fit_break)
    py, c = both["extractor.fit"]
    fast = TerrainExtractor(p)
    assert type(fast._est) is c.SeabedEstimator
    assert fit_window == 0 or type(fast._win) is both["extractor.window"][1].AdaptiveWindow
    assert fit_break == 0 or type(fast._brk) is both["extractor.kink"][1].SlopeBreak
    monkeypatch.setenv(_compiled.ENV_PURE, "1")
    slow = TerrainExtractor(p)
    assert type(slow._est) is py.SeabedEstimator
    snd = SounderArray(SounderParams(noise_std=0.3, dropout_prob=0.05, seed=4), load_seabed("table3"))
    twin = None
    outs_fast, outs_twin = [], []
    for k in range(400):
        x, y = -380.0 + 1.4 * k, -390.0 + 1.4 * k
        z = snd.seabed.depth(x, y) - 10.0 + 2.0 * math.sin(0.05 * k)
        th, psi = 0.05 * math.sin(0.1 * k), 0.785 + 0.05 * math.sin(0.02 * k)
        r = snd.measure(x, y, z, th, psi)
        args = (r.d1, r.d2, r.d3, r.valid1, r.valid2, r.valid3, z, th, 2.0)
        kw = dict(dt=0.5 if k else 0.0, x=x, y=y, psi=psi)
        o = fast.update(*args, **kw)
        assert o == slow.update(*args, **kw)
        if k == 200:
            twin = copy.deepcopy(fast)
        if twin is not None and k > 200:
            outs_fast.append(o)
            outs_twin.append(twin.update(*args, **kw))
        assert k < 20 or o.bottom_lock
    assert outs_fast == outs_twin and len(outs_fast) == 199


@needs_compiler
def test_track_memory_bit_identical(both):
    """The paper method's memory: its line (Theil-Sen), envelope and
    forgetting, compiled and source, on a ring that wraps around, with
    rounded positions (ties) and forgotten slots."""
    py, c = both["extractor.memory"]
    a, b = py.TrackMemory(), c.TrackMemory()
    rng = random.Random(23)
    lines = 0
    for k in range(3 * py.CAPACITY):
        s = round(rng.uniform(0.0, 0.5 * k + 5.0), 1)
        z = 90.0 - 0.1 * s + rng.gauss(0.0, 0.5) + (6.0 if rng.random() < 0.05 else 0.0)
        a.store(s, z)
        b.store(s, z)
        q = round(rng.uniform(-5.0, 0.5 * k + 10.0), 1)
        w, m = rng.choice((3.0, 10.0, 25.0)), rng.choice((0.05, 1.0))
        la = a.line(q, w, m)
        assert la == b.line(q, w, m)
        lines += la is not None
        assert a.envelope(q, 40.0, 0.3) == b.envelope(q, 40.0, 0.3)
        if k % 37 == 36:
            args = (s, z - 3.0, rng.uniform(-0.3, 0.3), rng.uniform(0.25, 1.0), 1.0, 10.0)
            a.forget_near(*args)
            b.forget_near(*args)
        assert a.slots() == b.slots() and a.n == b.n
    assert lines > 300 and math.inf in a.slots()[0]
    for _ in range(500):
        n = rng.randint(0, 20)
        x = [rng.choice([0.0, 1.0, rng.uniform(-10, 10)]) for _ in range(n)]
        z = [rng.uniform(60, 80) for _ in range(n)]
        assert py.theil_sen_line(x, z, 0.5) == c.theil_sen_line(x, z, 0.5)


@needs_compiler
def test_the_paper_method_with_its_gate_compiled_and_source(both, monkeypatch):
    """The extractor's paper method with the outlier gate and the preview
    (the slope_preview set's options) on noisy Table 3 pings: the compiled
    memory and the source give the same outputs."""
    from tfcosim_physics.extractor import ExtractorParams, TerrainExtractor
    from tfcosim_physics.seabed import load_seabed
    from tfcosim_physics.sounders import SounderArray, SounderParams
    py, c = both["extractor.memory"]
    p = ExtractorParams(method=0, outlier_gate=3.0, preview=1, preview_climb_deg=17.5)
    fast = TerrainExtractor(p)
    monkeypatch.setenv(_compiled.ENV_PURE, "1")
    slow = TerrainExtractor(p)
    assert type(fast._memory) is c.TrackMemory and type(slow._memory) is py.TrackMemory
    snd = SounderArray(SounderParams(noise_std=0.4, dropout_prob=0.1, seed=8), load_seabed("table3"))
    for k in range(300):
        x = y = -380.0 + 1.4 * k
        z = snd.seabed.depth(x, y) - 10.0 + 2.0 * math.sin(0.05 * k)
        th = 0.05 * math.sin(0.1 * k)
        r = snd.measure(x, y, z, th, 0.785)
        args = (r.d1, r.d2, r.d3, r.valid1, r.valid2, r.valid3, z, th, 2.0)
        assert fast.update(*args, dt=0.5 if k else 0.0) == slow.update(*args, dt=0.5 if k else 0.0)
    assert fast.rejected_outliers == slow.rejected_outliers > 0


def test_edited_source_never_runs_a_stale_copy(tmp_path, monkeypatch):
    """The copy is found by the hash of the source: edit the source and the
    same folder holds no copy for it, so the Python module runs."""
    pkg = tmp_path / "tfc_compiled_probe"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "vehicle").mkdir()
    (pkg / "vehicle" / "__init__.py").write_text("")
    here = Path(_compiled.__file__).parent
    shutil.copyfile(here / "vehicle" / "eom.py", pkg / "vehicle" / "eom.py")
    shutil.copyfile(here / "_cython_shim.py", pkg / "_cython_shim.py")
    before = _compiled.compiled_path("vehicle.eom", pkg)
    (pkg / "vehicle" / "eom.py").write_text((pkg / "vehicle" / "eom.py").read_text() + "\n# edited\n")
    after = _compiled.compiled_path("vehicle.eom", pkg)
    assert before.parent.name != after.parent.name and after.parent.parent == pkg / "_compiled"
    # a (fake) copy for the old source is never used for the new one
    before.parent.mkdir(parents=True)
    before.write_bytes(b"not an extension module")
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.import_module("tfc_compiled_probe")
    mod = _compiled.load("tfc_compiled_probe", "vehicle.eom")
    assert mod.__file__ == str(pkg / "vehicle" / "eom.py") and mod.COMPILED is False
    for n in [n for n in sys.modules if n.startswith("tfc_compiled_probe.")]:
        sys.modules.pop(n, None)
    sys.modules.pop("tfc_compiled_probe", None)


@needs_compiler
def test_pure_python_switch(both, monkeypatch):
    # loading the compiled copy leaves the module cache with the source module
    for name in _compiled.COMPILED_MODULES:
        assert _compiled.load("tfcosim_physics", name).COMPILED is True
        assert sys.modules[f"tfcosim_physics.{name}"].COMPILED is False
        assert importlib.import_module(f"tfcosim_physics.{name}").COMPILED is False
    monkeypatch.setenv(_compiled.ENV_PURE, "1")
    assert _compiled.load("tfcosim_physics", "controller.law").COMPILED is False
    assert AuvDynamics().compiled is False
    monkeypatch.setenv(_compiled.ENV_PURE, "0")
    assert _compiled.load("tfcosim_physics", "controller.law").COMPILED is True


@needs_compiler
def test_fmus_bundle_the_compiled_copies(both):
    from tfcosim.build.builder import fmu_files
    files = fmu_files("AuvDynamics")
    for name in _compiled.COMPILED_MODULES:
        rel = _compiled.compiled_path(name).relative_to(_compiled.compiled_path(name).parents[2]).as_posix()
        assert files[f"resources/tfcosim_components/{rel}"] == _compiled.compiled_path(name).read_bytes()
    # and no copy compiled from any other source
    assert sum("/_compiled/" in k for k in files) == len(_compiled.COMPILED_MODULES)


@needs_compiler
def test_fmus_run_the_compiled_copies_run_after_run(tmp_path, monkeypatch):
    """Inside FMUs the bundled physics package is imported once per process,
    from the first FMU's folder; later FMUs (other folders, the first one
    deleted) still find the compiled copies in their own folder."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    from tfcosim.build.builder import build_fmu

    fmu = build_fmu("SounderArray", tmp_path / "fmus")
    md = fmpy.read_model_description(str(fmu))
    ranges = [v.valueReference for v in md.modelVariables if v.name in ("d1", "d2", "d3")]
    assert len(ranges) == 3
    found, measured = [], []
    for k in range(3):
        unzip = tmp_path / f"unzipped{k}"
        fmpy.extract(str(fmu), str(unzip))
        if k == 2:           # the Python sources, also from a folder that is not the first one
            monkeypatch.setenv(_compiled.ENV_PURE, "1")
        s = FMU2Slave(guid=md.guid, unzipDirectory=str(unzip), modelIdentifier="SounderArray",
                      instanceName=f"v{k}")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        s.doStep(0.0, 0.5)
        measured.append(s.getReal(ranges))
        s.terminate()
        s.freeInstance()
        loaded = sys.modules["tfcosim_components._compiled"]._loaded
        found.append({p for p in loaded if unzip in p.parents})
        shutil.rmtree(unzip)
    assert [len(f) for f in found] == [1, 1, 0]   # this FMU's own compiled copy; none when told
    # the FMU's copies (compiled as components.*) never stand in for the source tree's modules
    for name in _compiled.COMPILED_MODULES:
        m = sys.modules.get(f"tfcosim_physics.{name}")
        assert m is None or m.COMPILED is False
    assert measured[0] == measured[1] == measured[2] and any(d > 0 for d in measured[0])


@needs_compiler
def test_the_extractor_fmu_runs_the_compiled_estimator(tmp_path, monkeypatch):
    """The TerrainExtractor FMU with method = 1 loads the compiled
    seabed_fit from its own folder (none when told not to) and gives the
    same outputs as the component in-process."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    from tfcosim_physics.extractor import ExtractorParams, TerrainExtractor
    from tfcosim.build.builder import build_fmu

    fmu = build_fmu("TerrainExtractor", tmp_path / "fmus")
    md = fmpy.read_model_description(str(fmu))
    var = {v.name: v for v in md.modelVariables}
    params = {"method": 1, "outlier_gate": 3.0, "preview": 1}

    def ping(k):
        valid = k % 11 != 5
        return {"d1": 23.0 - 0.04 * k if valid else 0.0, "d2": 10.0 + 0.02 * k, "d3": 20.5 + 0.01 * k,
                "valid1": valid, "valid2": True, "valid3": k % 7 != 3, "z": 55.0 + 0.01 * k,
                "theta": 0.02, "u": 2.0, "x": 0.9 * k, "y": 0.4 * k, "psi": 0.42}

    def put(s, values):
        for name, v in values.items():
            t = var[name].type
            {"Real": s.setReal, "Integer": s.setInteger, "Boolean": s.setBoolean}[t](
                [var[name].valueReference], [v])

    outputs = [var[n].valueReference for n in ("z_d", "z_seabed", "seabed_slope", "seabed_curvature")]
    runs, found = [], []
    for k, pure in enumerate(("0", "1")):
        monkeypatch.setenv(_compiled.ENV_PURE, pure)
        unzip = tmp_path / f"unzipped{k}"
        fmpy.extract(str(fmu), str(unzip))
        s = FMU2Slave(guid=md.guid, unzipDirectory=str(unzip), modelIdentifier="TerrainExtractor",
                      instanceName=f"e{k}")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        put(s, params)
        put(s, ping(0))
        s.enterInitializationMode()
        s.exitInitializationMode()
        out = [s.getReal(outputs)]
        for i in range(1, 60):
            put(s, ping(i))
            s.doStep(0.5 * (i - 1), 0.5)
            out.append(s.getReal(outputs))
        s.terminate()
        s.freeInstance()
        runs.append(out)
        loaded = sys.modules["tfcosim_components._compiled"]._loaded
        found.append({p.name.split(".")[0] for p in loaded if unzip in p.parents})
        shutil.rmtree(unzip)
    assert {"fit", "memory"} <= found[0] and not found[1]
    monkeypatch.setenv(_compiled.ENV_PURE, "0")
    ext = TerrainExtractor(ExtractorParams(**params))
    want = []
    for i in range(60):
        o = ext.update(**ping(i), dt=0.5 if i else 0.0)
        want.append([o.z_d, o.z_seabed, o.seabed_slope, o.seabed_curvature])
    assert runs[0] == runs[1] == want and ext._est.fit is not None


def test_the_sources_run_without_cython():
    """Where Cython is not installed the modules import the stand-in
    (components/_cython_shim.py) and give the same numbers."""
    import subprocess
    probe = ("import sys; sys.modules['cython'] = None\n"          # 'import cython' raises ImportError
             "import os; os.environ['TFCOSIM_PURE_PYTHON'] = '1'\n"
             "from tfcosim_physics.vehicle import AuvDynamics\n"
             "from tfcosim_physics.controller import BacksteppingController, ControllerParams\n"
             "from tfcosim_physics.seabed.analytic import TABLE3, TABLE3_BASE_DEPTH, GaussianSeabed\n"
             "import tfcosim_physics.vehicle.eom as e\n"
             "assert e.cython.__name__ == 'tfcosim_physics._cython_shim'\n"
             "v, c = AuvDynamics(), BacksteppingController(ControllerParams(tau_zd=1.0, zd_extrapolate=1))\n"
             "for k in range(200):\n"
             "    y = v.step(0.02, 0.1, -0.05, 600.0)\n"
             "    o = c.update(55.0, y.z, y.theta, y.q, y.u, y.w, y.x, y.y, y.psi, y.r, z_d_rate=0.2, dt=0.02)\n"
             "sb = GaussianSeabed(TABLE3_BASE_DEPTH, TABLE3)\n"
             "from tfcosim_physics.extractor import ExtractorParams, TerrainExtractor\n"
             "import tfcosim_physics.extractor.fit as f\n"
             "assert f.cython is e.cython\n"
             "ex = TerrainExtractor(ExtractorParams(method=1, outlier_gate=3.0, preview=1))\n"
             "for k in range(60):\n"
             "    oe = ex.update(23.1 - 0.05 * k, 10.0 + 0.02 * k, 19.9, True, True, k % 9 != 4, 55.0, 0.02, 2.0,\n"
             "                   dt=0.5 if k else 0.0, x=1.0 * k, y=0.3 * k, psi=0.29)\n"
             "assert oe.bottom_lock\n"
             "print(repr((v.state, tuple(o), sb.depth_and_gradient(12.0, -30.0), tuple(oe))))\n")
    from pathlib import Path
    root = Path(_compiled.__file__).resolve().parents[1]
    without = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=root)
    assert without.returncode == 0, without.stderr[-2000:]
    with_cython = subprocess.run([sys.executable, "-c", probe.replace("sys.modules['cython'] = None", "pass")
                                  .replace("assert e.cython.__name__ == 'tfcosim_physics._cython_shim'",
                                           "assert e.cython.__name__ == 'cython'")],
                                 capture_output=True, text=True, cwd=root)
    assert with_cython.returncode == 0, with_cython.stderr[-2000:]
    assert without.stdout == with_cython.stdout and without.stdout.startswith("((")
