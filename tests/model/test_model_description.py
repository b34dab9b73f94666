"""The description: presets, derived (estimated, dry) descriptions, bad input, independence from MuJoCo."""
import pathlib
import re

import numpy as np
import pytest
from model_helpers import (
    assert_model_matches_plant,
    make_plant,
    random_inputs,
    random_state,
)

import urvm_mj
from urvm_mj.hydro import coriolis_wrench
from urvm_mj.model import URVM, ArticulatedBodyModel, Link, Model, Thruster, Vehicle, dh_links, rnea
from urvm_mj.model.kinematics import hydrodynamic_bias
from urvm_mj.model.parts import axis_rotation


def test_public_names():
    assert urvm_mj.URVM is URVM and urvm_mj.ArticulatedBodyModel is ArticulatedBodyModel
    assert urvm_mj.State is not None


def test_model_source_never_imports_mujoco():
    """Only the MJCF reader touches MuJoCo; the description, Model/Data and the algorithms are
    plain numpy, and nothing in the model imports the plant."""
    src = pathlib.Path(urvm_mj.model.__file__).parent
    for f in src.glob("*.py"):
        text = f.read_text()
        imports_mujoco = bool(re.search(r"^\s*(import|from)\s+mujoco", text, re.M))
        assert imports_mujoco == (f.name == "mjcf_read.py"), f"{f.name}: imports mujoco = {imports_mujoco}"
        assert "plant" not in re.findall(r"from \.\.(\w+)", text), f"{f.name} imports the plant"


def test_thesis_numbers():
    d = URVM.thesis()
    assert d.n_joints == 3 and d.n_thrusters == 4 and d.density == 998.0 and d.gravity == 9.81
    assert d.vehicle.mass == 32.0 and d.vehicle.hydro.displaced_mass == 32.0
    np.testing.assert_array_equal(np.diag(d.vehicle.hydro.added_mass),
                                  [16.54, 18, 115.8, 2.654, 3.438, 0.249])
    for l in d.links:   # Table 5.1: a_{i-1} = 0.298 m, joint i along the link frame's z through its origin
        assert l.joint == "revolute" and l.mass == 1.0
        np.testing.assert_array_equal(l.pos, [0.298, 0, 0])
        np.testing.assert_array_equal(l.axis, [0, 0, 1])
        np.testing.assert_array_equal(l.anchor, [0, 0, 0])
        np.testing.assert_array_equal(np.diag(l.hydro.added_mass), [0, 0.1078, 0.1078, 0, 0.0017, 0.0017])
    # about the joint, the link inertia is the thesis' 0.0137 (assumption A9)
    m = Model(d)
    np.testing.assert_allclose(np.diag(m.I[1])[4:], [0.0137, 0.0137], atol=1e-12)
    # alpha_0, alpha_1, alpha_2 = 0, -pi/2, 0: each link frame is R_x(alpha) of its parent's
    for l, alpha in zip(d.links, [0.0, -np.pi / 2, 0.0]):
        np.testing.assert_allclose(l.rotation, axis_rotation(np.array([1.0, 0, 0]), alpha), atol=1e-15)


def test_estimated_scales_coefficients_and_drops_terms():
    d = URVM.thesis()
    e = d.estimated(scale=1.6, added_mass_coriolis=False, thrusters=False)
    np.testing.assert_allclose(e.vehicle.hydro.added_mass, 1.6 * d.vehicle.hydro.added_mass)
    np.testing.assert_allclose(e.vehicle.hydro.drag.coef, 1.6 * d.vehicle.hydro.drag.coef)
    np.testing.assert_allclose(e.vehicle.hydro.drag.rot_coef, 1.6 * d.vehicle.hydro.drag.rot_coef)
    assert e.links[1].hydro.drag.coef == pytest.approx(1.6 * 1.1)
    assert e.vehicle.hydro.displaced_mass == 32.0          # buoyancy is not a coefficient
    assert not e.added_mass_coriolis and not e.thruster_dynamics
    np.testing.assert_array_equal(e.thruster_map(), d.thruster_map())   # geometry kept for allocation
    model = ArticulatedBodyModel(e)
    s = random_state(np.random.default_rng(1), 3, 4)
    with pytest.raises(ValueError, match="no thruster dynamics"):
        model.forward_dynamics(s, voltage=np.ones(4))
    out = model.forward_dynamics(s, tau=[1, 0, 0])
    assert np.all(out.thrust == 0) and np.all(out.omega_dot == 0)
    # the only difference of the Coriolis flag, body by body: -C_A(nu_r) nu_r
    full = Model(d.estimated(scale=1.6, added_mass_coriolis=True, thrusters=True))
    est = model.model
    v, g = np.array([0.3, -0.2, 0.1, 0.5, -0.4, 0.8]), np.array([0, 0.1, 9.8])
    vf, af = np.array([0.2, 0, 0.1]), np.zeros(3)
    for i in range(full.nb):
        nu_r = v - np.concatenate((vf, np.zeros(3)))
        difference = hydrodynamic_bias(full, i, v, g, vf, af) - hydrodynamic_bias(est, i, v, g, vf, af)
        np.testing.assert_allclose(difference,
                                   coriolis_wrench(full.hydro[i].added_mass, nu_r), atol=1e-13)


def test_scaled_estimate_matches_the_plant_of_its_own_mjcf():
    """estimated(scale) changes coefficients consistently: its own MJCF in the plant agrees."""
    e = URVM.thesis().estimated(scale=1.6, added_mass_coriolis=True, thrusters=True)
    plant = make_plant(e.to_mjcf())
    model = ArticulatedBodyModel(e)
    assert_model_matches_plant(model, plant, np.random.default_rng(2), 10, ("nu_dot", "qdd"), 1e-8, "scaled")
    with pytest.raises(ValueError, match="estimated model"):
        URVM.thesis().estimated().to_mjcf()


def test_dry_has_no_fluid():
    d = URVM.thesis().dry()
    assert d.vehicle.hydro is None and all(l.hydro is None for l in d.links) and d.density == 0.0
    # no fluid: thrust vanishes whatever the propeller does
    s = random_state(np.random.default_rng(3), 3, 4)
    out = ArticulatedBodyModel(d).forward_dynamics(s, voltage=np.ones(4) * 5)
    assert np.all(out.thrust == 0)


def test_fixed_base_thesis_run_moves_only_joint_1():
    """docs/assumptions.md reference (5.3.2): tau = [2.5, 0, 0] from rest at q = 0: joints 2, 3 stay put."""
    m = ArticulatedBodyModel(URVM.thesis(), fixed_base=True)
    s = urvm_mj.State(q=np.zeros(3), qd=np.zeros(3), omega=np.zeros(4), ua=np.zeros(4))
    out = m.forward_dynamics(s, tau=[2.5, 0, 0])
    assert out.qdd[0] > 0
    np.testing.assert_allclose(out.qdd[1:], 0.0, atol=1e-12)
    # by hand: the straight arm turning about z1. Link i has its CoM at x_c = 0.11 + 0.298 (i - 1)
    # and its origin at r = 0.298 (i - 1) on x1; z1 is each link's own z or y axis, so it sees
    # 0.0016 (about the CoM) + x_c^2 (1 kg) + 0.0017 (rotational added inertia) + 0.1078 r^2
    # (transverse added mass of the origin moving along y1). At rest, neutrally buoyant, with
    # the CoB on the CoM, nothing else acts about z1.
    J = sum(0.0016 + (0.11 + 0.298 * i) ** 2 + 0.0017 + 0.1078 * (0.298 * i) ** 2 for i in range(3))
    assert out.qdd[0] == pytest.approx(2.5 / J, rel=1e-12)
    # released vehicle (5.3.3): the coupling stays in the horizontal plane (x, y, psi)
    free = ArticulatedBodyModel(URVM.thesis())
    out = free.forward_dynamics(s, tau=[2.5, 0, 0])
    np.testing.assert_allclose(out.nu_dot[[2, 3, 4]], 0.0, atol=1e-12)
    np.testing.assert_allclose(out.coupling_wrench[[2, 3, 4]], 0.0, atol=1e-12)


def test_deterministic_bit_identical():
    m = ArticulatedBodyModel(URVM.thesis())
    rng = np.random.default_rng(4)
    s = random_state(rng, 3, 4)
    tau, volt, wrench, cur = random_inputs(rng, 3, 4)
    a = m.forward_dynamics(s, tau=tau, voltage=volt, wrench=wrench, current=cur)
    b = ArticulatedBodyModel(URVM.thesis()).forward_dynamics(s, tau=tau, voltage=volt, wrench=wrench,
                                                             current=cur)
    for f in ("nu_dot", "qdd", "omega_dot", "ua_dot", "coupling_wrench", "I0", "beta0", "thrust"):
        assert np.array_equal(getattr(a, f), getattr(b, f))


def test_callable_current_is_read_at_the_state_time():
    m = ArticulatedBodyModel(URVM.thesis())
    rng = np.random.default_rng(5)
    s = random_state(rng, 3, 4)
    cur = (np.array([0.3, -0.1, 0.2]), np.array([0.05, 0.0, -0.1]))
    a = m.forward_dynamics(s, current=cur)
    b = m.forward_dynamics(s, current=lambda t: cur if t == s.t else (np.zeros(3), np.zeros(3)))
    np.testing.assert_array_equal(a.nu_dot, b.nu_dot)


# -- bad input ---------------------------------------------------------------------------------
def test_bad_dh_table_shape():
    with pytest.raises(ValueError, match=r"DH table must have shape \(n, 4\).*got shape \(3, 3\)"):
        dh_links(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="shape"):
        URVM.from_dh([0.0, 0.298, 0.0, 0.0])
    with pytest.raises(ValueError, match="joint_types has 1 entries for a DH table of 2 rows"):
        URVM.from_dh(np.zeros((2, 4)), ["revolute"])


def test_bad_joint_type():
    with pytest.raises(ValueError, match=r"link 'link2': joint type must be one of .*'spherical'"):
        URVM.from_dh(np.zeros((2, 4)), ["revolute", "spherical"])


@pytest.mark.parametrize("inertia, match", [
    (np.array([[1.0, 0.1, 0], [0.0, 1.0, 0], [0, 0, 1.0]]),
     r"not symmetric: I\[0,1\] = 0.1 but I\[1,0\] = 0.0"),
    ((1.0, 1.0, 0.0), "singular or not positive definite"),
    ((1.0, -1.0, 1.0), "singular or not positive definite"),
    ((0.1, 0.1, 1.0), "triangle inequality"),
    ((1.0, 1.0), "inertia must be 3 numbers"),
])
def test_bad_inertia(inertia, match):
    with pytest.raises(ValueError, match=match):
        Vehicle(mass=1.0, inertia=inertia)
    with pytest.raises(ValueError, match="link 'arm'"):
        Link(name="arm", joint="revolute", mass=1.0, com=(0, 0, 0), inertia=inertia)


def test_bad_masses_names_and_hydro():
    with pytest.raises(ValueError, match="mass: must be > 0"):
        Vehicle(mass=0.0, inertia=(1, 1, 1))
    with pytest.raises(ValueError, match="not symmetric"):
        from urvm_mj.model import Hydro
        A = np.eye(6)
        A[0, 1] = 0.5
        Hydro(added_mass=A, displaced_mass=1.0, buoyancy_center=(0, 0, 0))
    with pytest.raises(ValueError, match="name must be"):
        Thruster("a:b", (0, 0, 0), (1, 0, 0))
    with pytest.raises(ValueError, match="direction must be a non-zero"):
        Thruster("t", (0, 0, 0), (0, 0, 0))
    d = URVM.thesis()
    with pytest.raises(ValueError, match="body names must be unique"):
        URVM(vehicle=d.vehicle, links=(d.links[0], d.links[0]))


def test_bad_call_arguments():
    m = ArticulatedBodyModel(URVM.thesis())
    s = random_state(np.random.default_rng(6), 3, 4)
    with pytest.raises(ValueError, match="tau .* must have 3 entries, got 2"):
        m.forward_dynamics(s, tau=[1, 2])
    with pytest.raises(ValueError, match="voltage .* must have 4 entries"):
        m.forward_dynamics(s, voltage=[1, 2])
    with pytest.raises(ValueError, match="state.q has 2 entries; the model has 3 joints"):
        m.forward_dynamics(urvm_mj.State(q=[0, 0], qd=[0, 0]))
    with pytest.raises(ValueError, match="current must be"):
        m.forward_dynamics(s, current=[1, 2, 3])
    with pytest.raises(ValueError, match="fixed-base model"):
        ArticulatedBodyModel(URVM.thesis(), fixed_base=True).forward_dynamics(s)
    with pytest.raises(ValueError, match="qdd must have 3 entries"):
        rnea(m.model, m.data, s, np.zeros(6), np.zeros(2))
    with pytest.raises(ValueError, match=r"tau .* is not finite: \[1.0, nan, 0.0\]"):
        m.forward_dynamics(s, tau=[1, np.nan, 0])
    with pytest.raises(ValueError, match="current a_f .* is not finite"):
        m.forward_dynamics(s, current=(np.zeros(3), [0, np.inf, 0]))
    with pytest.raises(ValueError, match="ee_wrench .* must have 6 entries"):
        m.forward_dynamics(s, ee_wrench=[1, 2, 3])
    with pytest.raises(ValueError, match="state must be a urvm_mj.State"):
        m.forward_dynamics({"q": [0, 0, 0]})
