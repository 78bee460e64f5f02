"""Initial ("calculated") outputs, defaults, rest state and separate instances."""
import math

import pytest

from tfcosim_physics.controller import BacksteppingController, ControllerParams
from tfcosim_physics.extractor import ExtractorParams, TerrainExtractor
from tfcosim_physics.seabed import load_seabed
from tfcosim_physics.sounders import SounderArray, SounderParams
from tfcosim_physics.vehicle import AuvDynamics, VehicleInitial, VehicleParams
from fmu_harness import assert_close
from tfcosim.build.builder import FMU_MODULES


def test_controller_outputs_are_calculated_at_initialisation(open_fmu):
    """An importer reading outputs before the first step gets the law's values
    for the inputs set before exitInitializationMode, not zeros."""
    f = open_fmu("BacksteppingController")
    inputs = dict(z_d=50.0, z=60.0, u=2.0, theta=0.02, x=-400.0, y=-400.0, psi=0.7)
    f.set(**inputs)
    f.init()
    out = f.outputs()
    want = BacksteppingController(ControllerParams(), VehicleParams()).update(
        **{**dict(q=0.0, w=0.0, r=0.0, z_d_rate=0.0), **inputs}, dt=0.0)._asdict()
    assert_close(out, want)
    assert out["z_e"] == -10.0
    assert out["theta_d"] == pytest.approx(ControllerParams().theta_max)   # climb, saturated
    assert out["delta_s"] != 0.0 and out["tau_u"] != 0.0


def test_sounder_ranges_are_calculated_at_initialisation(open_fmu):
    sb = load_seabed("table3")
    pose = dict(x=-300.0, y=-310.0, z=sb.depth(-300.0, -310.0) - 15.0, theta=0.0, psi=math.pi / 4)
    f = open_fmu("SounderArray")
    f.set(**pose)
    f.init()
    out = f.outputs()
    assert_close(out, SounderArray(SounderParams(), sb).measure(**pose)._asdict())
    assert out["valid1"] and out["valid2"] and out["valid3"]
    assert out["h_true"] == pytest.approx(15.0, abs=1e-9)
    assert out["d2"] == pytest.approx(15.0, abs=0.5)       # middle beam points down


def test_vehicle_and_extractor_outputs_are_calculated_at_initialisation(open_fmu):
    v = open_fmu("AuvDynamics")
    v.set(x0=-400.0, y0=-400.0, z0=42.0, theta0=0.1, psi0=0.8, u0=1.7)
    v.init()
    assert_close(v.outputs(), AuvDynamics(VehicleParams(), VehicleInitial(
        x0=-400.0, y0=-400.0, z0=42.0, theta0=0.1, psi0=0.8, u0=1.7)).outputs()._asdict())

    ping = dict(d1=24.0, d2=12.1, d3=23.5, valid1=True, valid2=True, valid3=True, z=60.0,
                theta=0.01, u=2.0)
    e = open_fmu("TerrainExtractor")
    e.set(**ping)
    e.init()
    out = e.outputs()
    assert_close(out, TerrainExtractor(ExtractorParams()).update(**ping, dt=0.0)._asdict())
    assert out["bottom_lock"] and 55.0 < out["z_d"] < 70.0     # about z + h - h_d, not 0


@pytest.mark.parametrize("name", list(FMU_MODULES))
def test_every_fmu_runs_with_all_defaults(open_fmu, name):
    """Hosts that never pass Strings (or anything): all defaults must work."""
    f = open_fmu(name)
    f.init()
    for k in range(5):
        f.step(0.5 * k, 0.5)
    out = f.outputs()
    assert all(math.isfinite(float(v)) for v in out.values())
    if name == "SounderArray":
        assert f.get("terrain") == "table3"


def test_vehicle_at_rest_stays_at_rest(open_fmu):
    f = open_fmu("AuvDynamics")
    f.set(u0=0.0, theta0=0.0, z0=35.0)
    f.init()
    rest = f.outputs()
    for k in range(50):
        f.step(0.1 * k, 0.1)
    assert f.outputs() == rest
    assert rest["z"] == 35.0 and rest["u"] == 0.0


def test_two_vehicle_instances_keep_separate_state(open_fmu):
    a, b = open_fmu("AuvDynamics", "a"), open_fmu("AuvDynamics", "b")
    a.set(u0=2.0, delta_s=0.1, tau_u=600.0)
    b.set(u0=1.0, delta_s=-0.1, tau_u=100.0)
    a.init()
    b.init()
    ma = AuvDynamics(VehicleParams(), VehicleInitial(u0=2.0))
    mb = AuvDynamics(VehicleParams(), VehicleInitial(u0=1.0))
    for k in range(20):       # interleaved
        a.step(0.1 * k, 0.1)
        b.step(0.1 * k, 0.1)
        oa, ob = ma.step(0.1, 0.1, 0.0, 600.0), mb.step(0.1, -0.1, 0.0, 100.0)
    assert_close(a.outputs(), oa._asdict())
    assert_close(b.outputs(), ob._asdict())
    assert a.outputs() != b.outputs()


def test_two_sounder_instances_keep_separate_random_streams(open_fmu):
    sb = load_seabed("table3")
    pose = dict(x=-200.0, y=-200.0, z=sb.depth(-200.0, -200.0) - 12.0, theta=0.0, psi=0.78)
    a, b = open_fmu("SounderArray", "a"), open_fmu("SounderArray", "b")
    a.set(noise_std=0.5, seed=1, **pose)
    b.set(noise_std=0.5, seed=2, **pose)
    a.init()
    b.init()
    sa = SounderArray(SounderParams(noise_std=0.5, seed=1), sb)
    sb2 = SounderArray(SounderParams(noise_std=0.5, seed=2), sb)
    ra, rb = sa.measure(**pose), sb2.measure(**pose)
    for k in range(10):
        a.step(0.5 * k, 0.5)
        b.step(0.5 * k, 0.5)
        ra, rb = sa.measure(**pose), sb2.measure(**pose)
    assert_close(a.outputs(), ra._asdict())
    assert_close(b.outputs(), rb._asdict())
    assert a.get("d2") != b.get("d2")
