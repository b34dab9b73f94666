"""The controller's ABA against the MuJoCo-hosted plant (docs/model.md).

The force laws are shared; what these comparisons check independently is everything around
them: the articulated-body recursion, frames and kinematics, the added-mass inertia in the
articulated inertias versus in MuJoCo's mass matrix, the velocity terms, thruster inflow, the
coupling wrench.
"""
import mujoco
import numpy as np
import pytest
from model_helpers import (
    assert_close,
    make_plant,
    model_and_plant,
    plant_accelerations,
    random_inputs,
    random_state,
)

import urvm_mj
from urvm_mj.model import URVM, ArticulatedBodyModel
from urvm_mj.plant.layer import callbacks
from urvm_mj.state import quat_to_rotation

REL = 1e-8


@pytest.fixture(scope="module")
def thesis_plant():
    return make_plant()


@pytest.fixture(scope="module")
def thesis_model():
    return ArticulatedBodyModel(URVM.thesis())


def test_wet_thesis_matches_plant_at_200_random_states(thesis_plant, thesis_model):
    rng = np.random.default_rng(3)
    worst = 0.0
    for k in range(200):
        s = random_state(rng, 3, 4)
        tau, volt, wrench, cur = random_inputs(rng, 3, 4)
        out, ref = model_and_plant(thesis_model, thesis_plant, s, tau, volt, wrench, cur)
        for name in ("nu_dot", "qdd", "omega_dot", "ua_dot"):
            worst = max(worst, assert_close(getattr(out, name), getattr(ref, name), REL, f"state {k} {name}"))
        if k % 4 == 0:   # the plant's coupling wrench is an independent Newton-Euler sum over the arm
            assert_close(out.coupling_wrench, thesis_plant.coupling_wrench(), REL, f"state {k} coupling")
        assert_close(out.thrust, thesis_plant.thrust(), REL, f"state {k} thrust")
    print(f"worst relative error over 200 wet states: {worst:.2e}")


def test_I0_beta0_reproduce_nu_dot_with_an_extra_wrench(thesis_plant, thesis_model):
    """nu_dot = inv(I0) (f0 + beta0) for an additional CoM wrench f0 (the controller's use)."""
    rng = np.random.default_rng(4)
    for _ in range(10):
        s = random_state(rng, 3, 4)
        tau, volt, wrench, cur = random_inputs(rng, 3, 4)
        out = thesis_model.forward_dynamics(s, tau=tau, voltage=volt, current=cur)
        ref = plant_accelerations(thesis_plant, s, tau, volt, wrench, cur)
        assert_close(np.linalg.solve(out.I0, wrench + out.beta0), ref.nu_dot, REL, "I0/beta0")


def test_dry_matches_mujoco_dry_dynamics():
    plant = make_plant(added_mass=False, drag=False, buoyancy=False, thrusters=False)
    model = ArticulatedBodyModel(URVM.thesis().dry())
    rng = np.random.default_rng(5)
    for k in range(200):
        s = random_state(rng, 3, 4)
        tau, _, wrench, _ = random_inputs(rng, 3, 4)
        ref = plant_accelerations(plant, s, tau, None, wrench, (np.zeros(3), np.zeros(3)))
        out = model.forward_dynamics(s, tau=tau, wrench=wrench)
        assert_close(out.nu_dot, ref.nu_dot, REL, f"dry state {k} nu_dot")
        assert_close(out.qdd, ref.qdd, REL, f"dry state {k} qdd")


def _mujoco_link1_interaction(plant):
    """-(force of the vehicle on link 1) from MuJoCo's own cfrc_int, about the vehicle CoM, body frame.

    cfrc_int[b] is [torque; force] from the parent on body b, in the c-frame: world-oriented, at
    subtree_com of b's root body."""
    m, d = plant.model, plant.data
    with callbacks():
        mujoco.mj_rnePostConstraint(m, d)
    b = m.body("link1").id
    vb = plant.hydro.vehicle_body_id
    torque, force = d.cfrc_int[b][:3], d.cfrc_int[b][3:]
    ref_point = d.subtree_com[m.body_rootid[b]]
    torque_c = torque + np.cross(ref_point - d.xipos[vb], force)
    R = d.xmat[vb].reshape(3, 3)
    return -np.concatenate((R.T @ force, R.T @ torque_c))


def test_dry_coupling_wrench_matches_mujoco_interaction_force():
    plant = make_plant(added_mass=False, drag=False, buoyancy=False, thrusters=False)
    model = ArticulatedBodyModel(URVM.thesis().dry())
    rng = np.random.default_rng(6)
    for k in range(100):
        s = random_state(rng, 3, 4)
        tau, _, wrench, _ = random_inputs(rng, 3, 4)
        plant_accelerations(plant, s, tau, None, wrench, (np.zeros(3), np.zeros(3)))
        ref = _mujoco_link1_interaction(plant)
        out = model.forward_dynamics(s, tau=tau, wrench=wrench)
        assert_close(out.coupling_wrench, ref, REL, f"dry state {k} coupling vs cfrc_int")


def test_fixed_base_matches_fixed_base_plant():
    plant = make_plant(fixed_base=True)
    model = ArticulatedBodyModel(URVM.thesis(), fixed_base=True)
    rng = np.random.default_rng(7)
    for k in range(200):
        s = random_state(rng, 3, 4, fixed_base=True)
        tau, volt, _, cur = random_inputs(rng, 3, 4)
        out, ref = model_and_plant(model, plant, s, tau, volt, None, cur)
        assert np.all(out.nu_dot == 0.0)
        for name in ("qdd", "omega_dot", "ua_dot"):
            assert_close(getattr(out, name), getattr(ref, name), REL, f"fixed state {k} {name}")
        assert_close(out.coupling_wrench, plant.coupling_wrench(), REL, f"fixed state {k} coupling")


def test_end_effector_wrench_matches_plant_xfrc_applied(thesis_plant, thesis_model):
    """A world-frame wrench at the end effector, applied in MuJoCo via xfrc_applied (at the CoM)."""
    rng = np.random.default_rng(8)
    m, d = thesis_plant.model, thesis_plant.data
    b3 = m.body("link3").id
    try:
        for k in range(20):
            s = random_state(rng, 3, 4)
            tau, volt, wrench, cur = random_inputs(rng, 3, 4)
            ee = rng.normal(scale=3.0, size=6)
            thesis_plant.set_state(s)
            p_ee = thesis_plant.end_effector()
            d.xfrc_applied[b3, :3] = ee[:3]
            d.xfrc_applied[b3, 3:] = ee[3:] + np.cross(p_ee - d.xipos[b3], ee[:3])
            out, ref = model_and_plant(thesis_model, thesis_plant, s, tau, volt, wrench, cur, ee_wrench=ee)
            assert_close(out.nu_dot, ref.nu_dot, REL, f"ee state {k} nu_dot")
            assert_close(out.qdd, ref.qdd, REL, f"ee state {k} qdd")
    finally:
        d.xfrc_applied[:] = 0.0


def test_thesis_description_has_the_mjcf_frames(thesis_plant, thesis_model):
    """Forward kinematics of every frame at random q equals MuJoCo's xpos/xmat and the site."""
    rng = np.random.default_rng(9)
    m, d = thesis_plant.model, thesis_plant.data
    bodies = [thesis_plant.hydro.vehicle_body_id] + [m.body(f"link{i}").id for i in (1, 2, 3)]
    site = m.site("end_effector").id
    for _ in range(50):
        s = random_state(rng, 3, 4)
        thesis_plant.set_state(s)
        frames = thesis_model.frames(s)
        for (R, p), b in zip(frames[:4], bodies):
            np.testing.assert_allclose(p, d.xpos[b], atol=1e-12)
            np.testing.assert_allclose(R, d.xmat[b].reshape(3, 3), atol=1e-12)
        np.testing.assert_allclose(frames[4][1], d.site_xpos[site], atol=1e-12)
        np.testing.assert_allclose(thesis_model.end_effector(s), thesis_plant.end_effector(), atol=1e-12)


def test_thesis_description_has_the_mjcf_parameters(thesis_plant):
    """URVM.thesis() written as MJCF parses to the same plant parameters as mjcf/urvm.xml."""
    other = make_plant(URVM.thesis().to_mjcf())
    a, b = thesis_plant, other
    assert a.hydro.density == b.hydro.density
    for x, y in zip(a.hydro.bodies, b.hydro.bodies):
        assert x.name == y.name
        np.testing.assert_array_equal(x.added_mass, y.added_mass)
        assert x.displaced_mass == y.displaced_mass
        np.testing.assert_array_equal(x.buoyancy_center, y.buoyancy_center)
        assert type(x.drag) is type(y.drag)
        for f in x.drag.__dataclass_fields__:
            np.testing.assert_allclose(getattr(x.drag, f), getattr(y.drag, f), atol=1e-15)
    assert [t.params for t in a.hydro.thrusters] == [t.params for t in b.hydro.thrusters]
    np.testing.assert_allclose(a.thruster_map(), b.thruster_map(), atol=1e-15)
    np.testing.assert_allclose(URVM.thesis().thruster_map(), a.thruster_map(), atol=1e-15)
    for i in range(1, a.model.nbody):
        np.testing.assert_allclose(a._rigid[i], b._rigid[i], atol=1e-15)
        np.testing.assert_allclose(a.model.body_pos[i], b.model.body_pos[i], atol=1e-15)
        np.testing.assert_allclose(quat_to_rotation(a.model.body_quat[i]),
                                   quat_to_rotation(b.model.body_quat[i]),
                                   atol=1e-15)


def test_wet_thesis_matches_native_plant_backend():
    """The same comparison against the native (C plugin) plant backend, when it is built; its
    currents are Constant/Step/Pulse, so here a constant current (a_f = 0)."""
    import inspect

    from urvm_mj.hydro import Constant
    if "backend" not in inspect.signature(urvm_mj.Plant).parameters:
        pytest.skip("this Plant has a single backend")
    from urvm_mj.plant import backends
    ok, why = backends.native_available()
    if not ok:
        pytest.skip(f"native backend not available: {why}")
    plant = urvm_mj.Plant(backend="native")
    model = ArticulatedBodyModel(URVM.thesis())
    rng = np.random.default_rng(10)
    for k in range(50):
        s = random_state(rng, 3, 4)
        tau, volt, wrench, (v_f, _) = random_inputs(rng, 3, 4)
        plant.set_current(Constant(tuple(v_f)))
        plant.set_state(s)
        ref = plant.accelerations(tau=tau, voltage=volt, wrench=wrench)
        out = model.forward_dynamics(s, tau=tau, voltage=volt, wrench=wrench, current=(v_f, np.zeros(3)))
        for name in ("nu_dot", "qdd", "omega_dot", "ua_dot"):
            assert_close(getattr(out, name), getattr(ref, name), REL, f"native state {k} {name}")
