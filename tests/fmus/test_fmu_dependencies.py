"""The dependencies declared in ModelStructure hold numerically.

Feedthrough FMUs: an output whose ``Outputs/Unknown`` does not list an input
must not change when only that input changes (after a step, and during
Initialization Mode). For the controller and the sounders the declarations
are also tight: every declared Real input moves every Real output that
declares it at the chosen operating point. The vehicle has no feedthrough.
"""
import pytest

from tfcosim_physics.seabed import load_seabed
from tfcosim_physics.sounders import SounderArray, SounderParams


def _declared(md):
    return {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}


def _sounder_point():
    sb = load_seabed("table3")
    x, y = -100.0, -97.0
    return dict(x=x, y=y, z=sb.depth(x, y) - 12.0, theta=0.02, psi=0.8)


def _extractor_point():
    p = _sounder_point()
    r = SounderArray(SounderParams(), load_seabed("table3")).measure(**p)
    assert r.valid1 and r.valid2 and r.valid3
    return dict(d1=r.d1, d2=r.d2, d3=r.d3, valid1=True, valid2=True, valid3=True,
                z=p["z"], theta=p["theta"], u=2.0, x=p["x"], y=p["y"], psi=p["psi"])


def _cases():
    """id -> (FMU, parameters, operating point, perturbed value per input,
    pairs (input, output) exempt from the tightness check, or None for no
    tightness check)."""
    ctl = dict(z_d=60.0, z=60.0, theta=-0.1, q=0.001, u=2.0, w=0.001, x=0.0, y=0.0, psi=0.78,
               r=0.001, z_d_rate=0.2)   # unsaturated alpha_1, delta_s, delta_r, tau_u
    ctl_d = dict(z_d=1e-3, z=1e-3, theta=1e-3, q=1e-3, u=1e-3, w=1e-3, x=1.0, y=1.0, psi=5e-3,
                 r=1e-3, z_d_rate=1e-3)
    ctl_p = {k: ctl[k] + d for k, d in ctl_d.items()}
    son = _sounder_point()
    son_d = dict(x=0.5, y=0.5, z=0.3, theta=0.01, psi=0.05)
    ext = _extractor_point()
    ext_p = {k: (not v if isinstance(v, bool) else v + {"u": 0.2, "theta": 0.01}.get(k, 0.3))
             for k, v in ext.items()}
    return {
        # z_e depends on z_d_rate only through the command extrapolation
        "controller-paper": ("BacksteppingController", {}, ctl, ctl_p, {("z_d_rate", "z_e")}),
        "controller-extrapolate": ("BacksteppingController", {"zd_extrapolate": 1}, ctl, ctl_p, set()),
        # age (the reading's delay) depends on the range only with latency_s > 0; here it is 0
        "sounders": ("SounderArray", {}, son, {k: son[k] + d for k, d in son_d.items()},
                     {(k, "age") for k in son_d}),
        "extractor-paper": ("TerrainExtractor", {}, ext, ext_p, None),
        "extractor-preview": ("TerrainExtractor", {"preview": 1}, ext, ext_p, None),
        "extractor-estimator": ("TerrainExtractor", {"method": 1, "preview": 1, "outlier_gate": 3.0},
                                ext, ext_p, None),
    }


CASES = _cases()


@pytest.mark.parametrize("case", list(CASES))
def test_outputs_after_a_step_depend_only_on_declared_inputs(open_fmu, unzipped, case):
    name, params, base, perturbed, exempt = CASES[case]
    deps = _declared(unzipped[name][1])

    def run(change):
        f = open_fmu(name)
        f.set(**params, **base)
        f.init()
        f.set(**change)
        f.step(0.0, 1e-3)
        return f.outputs()

    ref = run({})
    for inp, value in perturbed.items():
        out = run({inp: value})
        for o in out:
            if inp not in deps[o]:
                assert out[o] == ref[o], f"{name}.{o} changed with undeclared input {inp}"
            elif (exempt is not None and (inp, o) not in exempt and isinstance(ref[o], float)
                  and isinstance(value, float)):
                assert out[o] != ref[o], f"{name}.{o} declares {inp} but does not depend on it here"


@pytest.mark.parametrize("case", list(CASES))
def test_initialization_mode_outputs_follow_inputs_without_side_effects(open_fmu, unzipped, case):
    """Before exitInitializationMode the outputs are computed from the current
    inputs (for importers that exchange values during initialisation), only
    declared inputs move them, reading them has no side effect, and the
    values after exitInitializationMode are the same."""
    name, params, base, perturbed, _ = CASES[case]
    deps = _declared(unzipped[name][1])
    f = open_fmu(name)
    f.set(**params, **base)
    ref = f.outputs()
    assert f.outputs() == ref
    moved = set()
    for inp, value in perturbed.items():
        f.set(**{inp: value})
        out = f.outputs()
        f.set(**{inp: base[inp]})
        for o in out:
            if inp not in deps[o]:
                assert out[o] == ref[o], f"{name}.{o} changed with undeclared input {inp}"
            elif out[o] != ref[o]:
                moved.add(o)
    assert moved, "no output reacted to any input in Initialization Mode"
    assert f.outputs() == ref
    f.init()
    assert f.outputs() == ref


def test_controller_dependencies_are_the_ones_derived_from_the_law(unzipped):
    deps = _declared(unzipped["BacksteppingController"][1])
    assert deps == {
        "delta_s": {"z_d", "z", "theta", "q", "u", "w", "z_d_rate"},
        "delta_r": {"x", "y", "psi", "r", "u", "chi"},     # chi: the course over the ground (course_hold)
        "tau_u": {"u", "w", "q"},
        "theta_d": {"z_d", "z", "u", "z_d_rate"},
        "z_e": {"z_d", "z", "z_d_rate"},
    }


def test_vehicle_declares_no_feedthrough(unzipped):
    md = unzipped["AuvDynamics"][1]
    from tfcosim_physics.vehicle import VehicleOutputs
    assert len(md.outputs) == len(VehicleOutputs._fields) and all(u.dependencies == [] for u in md.outputs)


def test_vehicle_outputs_do_not_depend_on_inputs_set_after_a_step(open_fmu):
    a, b = open_fmu("AuvDynamics", "a"), open_fmu("AuvDynamics", "b")
    a.set(delta_s=0.2, tau_u=800.0)
    b.set(delta_s=0.2, tau_u=800.0)
    a.init()
    b.init()
    a.step(0.0, 0.5)
    b.step(0.0, 0.5)
    ref = b.outputs()
    a.set(delta_s=-0.3, delta_r=0.25, tau_u=0.0)     # changed only after the step
    assert a.outputs() == ref
    a.step(0.5, 0.5)
    b.step(0.5, 0.5)
    assert a.outputs() != b.outputs()              # the inputs do act, through the integration


def test_vehicle_initial_unknowns_depend_only_on_declared_knowns(open_fmu, unzipped):
    """In Initialization Mode each output moves only with the knowns listed in
    InitialUnknowns (x with x0, ...; v, w, q, r with nothing)."""
    md = unzipped["AuvDynamics"][1]
    init_deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    assert init_deps["x"] == {"x0"} and init_deps["w"] == set()
    f = open_fmu("AuvDynamics")
    # a sheared current and a drifting navigation, so that every declared known acts
    f.set(current_speed=0.5, current_dir_deg=30.0, current_shear=0.01, nav_drift_fraction=0.01,
          nav_heading_bias_deg=1.0)
    ref = f.outputs()
    knowns = [v for v in md.modelVariables if v.causality in ("input", "parameter") and v.type == "Real"]
    for v in knowns:
        old = float(v.start)
        new = old * 1.1 if old else 0.1
        f.set(**{v.name: new})
        out = f.outputs()
        f.set(**{v.name: old})
        for o in out:
            if v.name in init_deps[o]:
                assert out[o] != ref[o], (o, v.name)
            else:
                assert out[o] == ref[o], (o, v.name)
