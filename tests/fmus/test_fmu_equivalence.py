"""Each FMU, driven through the FMI C API, reproduces its component called
directly (to 1e-12; in practice bit for bit), with non-default parameters,
after initialisation and after every step."""
import math

import numpy as np
import pytest

from tfcosim_physics.controller import BacksteppingController, ControllerParams
from tfcosim_physics.extractor import ExtractorParams, TerrainExtractor
from tfcosim_physics.seabed import load_seabed
from tfcosim_physics.sounders import SounderArray, SounderParams
from tfcosim_physics.vehicle import AuvDynamics, VehicleInitial, VehicleParams
from fmu_harness import assert_close


def _run(fmu, params, input_rows, steps):
    """Set params and the first inputs, initialise, then step with each row of
    inputs; returns the outputs after init and after every step."""
    fmu.set(**params, **input_rows[0])
    fmu.init()
    outs = [fmu.outputs()]
    t = 0.0
    for row, h in zip(input_rows[1:], steps):
        fmu.set(**row)
        fmu.step(t, h)
        t += h
        outs.append(fmu.outputs())
    return outs


def test_auv_dynamics_equals_component(open_fmu):
    params = dict(x0=-400.0, y0=-400.0, z0=30.0, theta0=0.05, psi0=0.3, u0=1.5, Z_w=-2.5e4,
                  M_ds=-2.0e3)
    rows = [dict(delta_s=0.0, delta_r=0.0, tau_u=300.0)]
    rng = np.random.default_rng(3)
    for _ in range(40):
        rows.append(dict(delta_s=float(rng.uniform(-0.6, 0.6)),     # also beyond the fin limit
                         delta_r=float(rng.uniform(-0.3, 0.3)), tau_u=float(rng.uniform(0, 1500))))
    steps = [(0.02, 0.05, 0.013, 0.5)[i % 4] for i in range(40)]
    got = _run(open_fmu("AuvDynamics"), params, rows, steps)

    vp = VehicleParams(Z_w=-2.5e4, M_ds=-2.0e3)
    vi = VehicleInitial(x0=-400.0, y0=-400.0, z0=30.0, theta0=0.05, psi0=0.3, u0=1.5)
    model = AuvDynamics(vp, vi)
    want = [model.outputs()._asdict()]
    for row, h in zip(rows[1:], steps):
        want.append(model.step(h, row["delta_s"], row["delta_r"], row["tau_u"])._asdict())
    for g, w in zip(got, want):
        assert_close(g, w)
    assert got[-1]["x"] != got[0]["x"]          # it moved


def _poses(n=30):
    """Along the Table 3 diagonal about 12 m above the seabed, pitching and yawing."""
    seabed = load_seabed("table3")
    poses = []
    for k in range(n):
        s = -400.0 + 4.0 * k           # 5.7 m a ping: the fit window holds the 8 points of a first lock
        z = seabed.depth(s, s + 3.0) - 12.0 + 3.0 * math.sin(0.3 * k)
        poses.append(dict(x=s, y=s + 3.0, z=z, theta=0.08 * math.sin(0.5 * k),
                          psi=math.pi / 4 + 0.05 * math.cos(k)))
    return poses


def test_sounder_array_equals_component_with_noise_and_dropout(open_fmu):
    params = dict(alpha1_deg=35.0, noise_std=0.3, dropout_prob=0.2, seed=7, range_max=80.0)
    poses = _poses()
    got = _run(open_fmu("SounderArray"), params, poses, [0.5] * (len(poses) - 1))

    sa = SounderArray(SounderParams(alpha1_deg=35.0, noise_std=0.3, dropout_prob=0.2, seed=7,
                                    range_max=80.0), load_seabed("table3"))
    want = [sa.measure(**p)._asdict() for p in poses]
    for g, w in zip(got, want):
        assert_close(g, w)
    assert any(g["valid1"] for g in got) and not all(g["valid1"] for g in got)   # dropouts happen


def _pings():
    """Realistic pings over table3, plus a few without bottom lock."""
    sa = SounderArray(SounderParams(), load_seabed("table3"))
    rows = []
    for k, p in enumerate(_poses()):
        r = sa.measure(**p)
        row = dict(d1=r.d1, d2=r.d2, d3=r.d3, valid1=r.valid1, valid2=r.valid2, valid3=r.valid3,
                   z=p["z"], theta=p["theta"], u=2.0 + 0.01 * k, x=p["x"], y=p["y"], psi=p["psi"])
        if k in (7, 8, 15):
            row.update(valid1=False, valid2=False, valid3=False, d1=0.0, d2=0.0, d3=0.0)
        if k == 20:
            row.update(valid3=False, d3=0.0)
        rows.append(row)
    return rows


@pytest.mark.parametrize("extra", [{}, {"preview": 1, "preview_horizon": 30.0},
                                   {"method": 1, "outlier_gate": 3.0, "preview": 1}],
                         ids=["paper", "preview", "estimator"])
def test_terrain_extractor_equals_component(open_fmu, extra):
    params = dict(h_d=12.0, T=2.0, alpha1_deg=30.0, lost_climb_rate=0.5, **extra)
    rows = _pings()
    got = _run(open_fmu("TerrainExtractor"), params, rows, [0.5] * (len(rows) - 1))

    ex = TerrainExtractor(ExtractorParams(**params))
    want = [ex.update(**rows[0], dt=0.0)._asdict()] + [ex.update(**r, dt=0.5)._asdict() for r in rows[1:]]
    for g, w in zip(got, want):
        assert_close(g, w)
    assert {g["feature_case"] for g in got} - {0}      # real slope cases occurred
    if extra.get("method") == 1:      # the fit gives the command from its first lock on 8 points
        assert [g["bottom_lock"] for g in got[:4]] == [False, False, False, True]
        assert all(g["bottom_lock"] for g in got[3:]) and got[5]["seabed_curvature"] != 0.0
    else:
        assert not got[7]["bottom_lock"] and got[6]["bottom_lock"]


@pytest.mark.parametrize("extra", [{}, {"zd_extrapolate": 1, "extrapolate_max": 0.3}],
                         ids=["paper", "extrapolate"])
def test_backstepping_controller_equals_component(open_fmu, extra):
    params = dict(c1=0.3, c2=2.0, c3=1.5, theta_max=0.35, x_goal=300.0, y_goal=-200.0, **extra)
    rng = np.random.default_rng(11)
    rows = []
    for k in range(60):
        if k % 25 == 0:          # the 2 Hz command is held for 25 controller steps
            z_d, z_d_rate = float(rng.uniform(20, 80)), float(rng.uniform(-0.5, 0.5))
        rows.append(dict(z_d=z_d, z=z_d + float(rng.uniform(-3, 3)), theta=float(rng.uniform(-0.3, 0.3)),
                         q=float(rng.uniform(-0.05, 0.05)), u=float(rng.uniform(0.2, 3.0)),
                         w=float(rng.uniform(-0.2, 0.2)), x=float(rng.uniform(-500, 500)),
                         y=float(rng.uniform(-500, 500)), psi=float(rng.uniform(-3, 3)),
                         r=float(rng.uniform(-0.05, 0.05)), z_d_rate=z_d_rate))
    got = _run(open_fmu("BacksteppingController"), {**params, "M_ds": -2.2e3}, rows,
               [0.02] * (len(rows) - 1))

    ctl = BacksteppingController(ControllerParams(**params), VehicleParams(M_ds=-2.2e3))
    want = [ctl.update(**rows[0], dt=0.0)._asdict()] + [ctl.update(**r, dt=0.02)._asdict()
                                                        for r in rows[1:]]
    for g, w in zip(got, want):
        assert_close(g, w)
