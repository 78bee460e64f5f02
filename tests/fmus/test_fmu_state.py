"""fmi2GetFMUstate / fmi2SetFMUstate restore everything, including the
component's internal state (integrator state, random stream, held command,
preview buffer): run, save, run on, restore, rerun -> identical numbers."""
import math

import pytest
from fmpy.fmi1 import FMICallException

from tfcosim_physics.seabed import load_seabed

_SB = load_seabed("table3")


def _vehicle_inputs(k):
    return dict(delta_s=0.2 * math.sin(0.3 * k), delta_r=0.1 * math.cos(0.2 * k), tau_u=400.0 + 20 * k)


def _sounder_inputs(k):
    x = -300.0 + 10.0 * k
    return dict(x=x, y=x, z=_SB.depth(x, x) - 12.0, theta=0.03 * math.sin(k), psi=0.78)


def _extractor_inputs(k):
    valid = k % 7 != 3
    return dict(d1=24.0 + 0.3 * k if valid else 0.0, d2=12.0 + 0.1 * math.sin(k), d3=23.0 - 0.2 * k,
                valid1=valid, valid2=True, valid3=k % 5 != 0, z=60.0 - 0.1 * k, theta=0.01, u=2.0,
                x=1.0 * k, y=0.5 * k, psi=0.46)


def _controller_inputs(k):
    return dict(z_d=55.0 + (k // 5), z=60.0 - 0.05 * k, theta=0.02, q=0.001, u=2.0, w=0.01,
                x=-400.0 + k, y=-400.0, psi=0.7, r=0.0, z_d_rate=-0.1 * (k // 5))


CASES = {
    "AuvDynamics": ({"u0": 1.8}, _vehicle_inputs, 0.1),
    "SounderArray": ({"noise_std": 0.4, "dropout_prob": 0.2, "seed": 5}, _sounder_inputs, 0.5),
    "TerrainExtractor": ({"preview": 1}, _extractor_inputs, 0.5),
    "TerrainExtractor[estimator]": ({"method": 1, "outlier_gate": 3.0, "preview": 1}, _extractor_inputs, 0.5),
    "BacksteppingController": ({"zd_extrapolate": 1, "c1": 0.3, "tau_zd": 0.8}, _controller_inputs, 0.02),
}


@pytest.mark.parametrize("name", list(CASES))
def test_get_and_set_fmu_state_reproduce_the_run(open_fmu, name):
    params, inputs, h = CASES[name]
    f = open_fmu(name.split("[")[0])
    f.set(**params)
    f.init()

    def run(k0, n):
        out = []
        for k in range(k0, k0 + n):
            f.set(**inputs(k))
            f.step(k * h, h)
            out.append(f.outputs())
        return out

    run(0, 8)
    state = f.fmu.getFMUstate()
    first = run(8, 12)
    f.fmu.setFMUstate(state)
    again = run(8, 12)
    f.fmu.setFMUstate(state)             # a snapshot can be restored more than once
    third = run(8, 12)
    f.fmu.freeFMUstate(state)
    assert first == again == third
    assert first[0] != first[-1]


def test_vehicle_state_survives_serialisation(open_fmu):
    f = open_fmu("AuvDynamics")
    f.set(u0=2.0, delta_s=0.1, tau_u=500.0)
    f.init()
    for k in range(10):
        f.step(0.1 * k, 0.1)
    blob = f.fmu.serializeFMUstate(f.fmu.getFMUstate())
    assert isinstance(blob, bytes) and len(blob) > 100
    ref = []
    for k in range(10, 20):
        f.step(0.1 * k, 0.1)
        ref.append(f.outputs())

    g = open_fmu("AuvDynamics", "restored")      # another instance of the same FMU
    g.init()
    g.fmu.setFMUstate(g.fmu.deSerializeFMUstate(blob))
    assert g.get("u0") == 2.0 and g.get("delta_s") == 0.1     # variables came back too
    out = []
    for k in range(10, 20):
        g.step(0.1 * k, 0.1)
        out.append(g.outputs())
    assert out == ref


def test_serialisation_where_unsupported_fails_cleanly(open_fmu):
    f = open_fmu("SounderArray")
    f.init()
    state = f.fmu.getFMUstate()
    with pytest.raises(FMICallException):
        f.fmu.serializeFMUstate(state)
    assert "canSerializeFMUstate=false" in f.error_text()
    with pytest.raises(FMICallException):                      # garbage bytes
        f.fmu.setFMUstate(f.fmu.deSerializeFMUstate(b"not a state"))
    assert "cannot deserialise FMU state" in f.error_text()


def test_state_of_another_fmu_is_rejected(open_fmu):
    v = open_fmu("AuvDynamics")
    v.init()
    blob = v.fmu.serializeFMUstate(v.fmu.getFMUstate())
    c = open_fmu("BacksteppingController")
    c.init()
    with pytest.raises(FMICallException):
        c.fmu.setFMUstate(c.fmu.deSerializeFMUstate(blob))
    assert "belongs to 'AuvDynamics'" in c.error_text()
