"""A second, different vehicle written by hand as annotated MJCF with general frames: tilted joint
axes (along no body axis) through off-origin anchors, rotated body offsets, a slide joint, a
branch (two links on the vehicle: a tree, not a chain), joint armature, damping and a spring,
full coupled 6x6 added masses, box drag on the vehicle and on a link, cylinder and capsule drag
on links, its own tilted thrusters.

The plant (MuJoCo + either hydrodynamic backend) and the controller's model (``aba`` on
``URVM.from_mjcf`` of the same text) agree to 1e-12 at random states, with a current; nothing
below is specific to this vehicle except the XML.
"""

import numpy as np
import pytest
from model_helpers import assert_close, random_inputs, random_state

import urvm_mj
from urvm_mj.hydro import Step
from urvm_mj.model import URVM, Data, Model, aba, crba, dense_forward_dynamics, frames, rnea
from urvm_mj.model.description import differences
from urvm_mj.plant import backends
from urvm_mj.state import rotation_to_euler

REL = 1e-12


def _spd(seed, n, scale, coupling=0.3):
    """A symmetric positive definite matrix with every off-diagonal entry non-zero."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    return scale * (np.diag(rng.uniform(1.0, 2.0, n)) + coupling * (A @ A.T) / n)


def _nums(a):
    return " ".join(repr(float(x)) for x in np.ravel(a))


HULL_MA = _spd(1, 6, 20.0)
SHOULDER_MA = _spd(2, 6, 0.2)
HEALEY = "70.15 1133.2 17790 0.954 0.910 0.0381 2 0.5235987755982988 0.00445 1.75 1.2"
HEALEY_BIG = "60.0 1000.0 16000 0.95 0.9 0.05 2.5 0.6 0.006 1.7 1.1"

XML = f"""
<mujoco model="tilted-rov">
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 9.81"/>
  <default><geom contype="0" conaffinity="0" density="0"/></default>
  <worldbody>
    <body name="hull" pos="0.4 -0.3 1.2" quat="0.96 0.1 -0.2 0.15">
      <freejoint/>
      <inertial pos="0.03 -0.02 0.05" mass="45" fullinertia="1.1 1.8 2.1 0.05 -0.03 0.02"/>
      <geom name="hull_box" type="box" size="0.35 0.25 0.12"/>
      <site name="port" pos="-0.35 -0.2 0.02" quat="0.98 0 0.05 0.2"/>
      <site name="stbd" pos="-0.35 0.2 0.02" euler="0.1 -0.05 -0.3"/>
      <site name="vert" pos="0.1 0.02 -0.1" euler="0.4 0.2 0"/>
      <body name="shoulder" pos="0.3 0.05 0.1" quat="0.9 0.2 -0.3 0.1">
        <joint name="j1" type="hinge" axis="0.3 -0.5 0.8" pos="0.02 0.01 -0.03" damping="0.4"
               armature="0.01"/>
        <inertial pos="0.08 0.01 -0.005" mass="1.5" fullinertia="0.002 0.01 0.011 0.0003 0.0001 0.0002"/>
        <geom name="shoulder_tube" type="cylinder" fromto="0 0 0 0.2 0.03 -0.02" size="0.04"/>
        <body name="slider" pos="0.2 0.01 0" euler="0.3 -0.4 0.5">
          <joint name="j2" type="slide" axis="0.6 0.3 -0.2" stiffness="30" springref="0.05" damping="2"/>
          <inertial pos="0.01 0 0.02" quat="0.8 0.6 0 0" mass="0.8" diaginertia="0.001 0.0012 0.0015"/>
          <geom name="slider_box" type="box" size="0.06 0.03 0.025"/>
          <body name="wrist" pos="0.06 0.02 -0.01" quat="0.7 -0.1 0.7 0.1">
            <joint name="j3" type="hinge" axis="-0.2 0.9 0.4" pos="0 0.01 0.02"/>
            <inertial pos="0.05 0 0.01" mass="0.6" diaginertia="0.0004 0.002 0.0021"/>
            <geom name="wrist_pin" type="capsule" fromto="0 0 0 0.12 -0.01 0.02" size="0.02"/>
            <site name="end_effector" pos="0.12 -0.01 0.02"/>
          </body>
        </body>
      </body>
      <body name="camera" pos="-0.1 0.15 0.13" euler="0.5 0 -0.7">
        <joint name="pan" type="hinge" axis="0.1 0.2 1" pos="0.01 0 0" armature="0.005"/>
        <inertial pos="0 0.02 0.03" mass="0.9" diaginertia="0.002 0.0025 0.003"/>
        <geom name="camera_can" type="cylinder" pos="0 0.02 0.03" zaxis="1 0.3 0.2" size="0.05 0.07"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="m1" joint="j1"/>
    <motor name="m2" joint="j2"/>
    <motor name="m3" joint="j3"/>
    <motor name="m4" joint="pan"/>
    <general name="port" site="port" gear="1 0 0 0 0 0" dyntype="user" actdim="2" gaintype="fixed" gainprm="0"
             biastype="user"/>
    <general name="stbd" site="stbd" gear="0.6 0 0.8 0 0 0" dyntype="user" actdim="2" gaintype="fixed"
             gainprm="0" biastype="user"/>
    <general name="vert" site="vert" gear="0 0 1 0 0 0" dyntype="user" actdim="2" gaintype="fixed" gainprm="0"
             biastype="user"/>
  </actuator>
  <custom>
    <numeric name="urvm:fluid:density" data="1025"/>
    <numeric name="urvm:hull:added_mass" data="{_nums(HULL_MA)}"/>
    <numeric name="urvm:hull:displaced_mass" data="46"/>
    <numeric name="urvm:hull:buoyancy_center" data="0.02 0.01 -0.04"/>
    <numeric name="urvm:hull:drag_coef" data="0.9 1.1 1.3"/>
    <numeric name="urvm:hull:rot_drag_coef" data="0 1.2 1.5  1.1 0 1.4  1.3 0.9 0"/>
    <numeric name="urvm:shoulder:added_mass" data="{_nums(SHOULDER_MA)}"/>
    <numeric name="urvm:shoulder:displaced_mass" data="1.4"/>
    <numeric name="urvm:shoulder:drag_coef" data="1.1"/>
    <numeric name="urvm:slider:added_mass" data="0.2 0.3 0.25 0.001 0.002 0.0015"/>
    <numeric name="urvm:slider:displaced_mass" data="0.7"/>
    <numeric name="urvm:slider:buoyancy_center" data="0.0 0.01 0.0"/>
    <numeric name="urvm:slider:drag_coef" data="1.0 1.2 1.1"/>
    <numeric name="urvm:slider:drag_area" data="0.003 0.006 0.0072"/>
    <numeric name="urvm:wrist:added_mass" data="0 0.05 0.05 0 0.0003 0.0003"/>
    <numeric name="urvm:wrist:displaced_mass" data="0.55"/>
    <numeric name="urvm:wrist:drag_coef" data="1.2"/>
    <text name="urvm:camera:drag_geom" data="camera_can"/>
    <numeric name="urvm:camera:added_mass" data="0.4 0.5 0.6 0.003 0.004 0.005"/>
    <numeric name="urvm:camera:displaced_mass" data="1.0"/>
    <numeric name="urvm:camera:drag_coef" data="0.8"/>
    <numeric name="urvm:thruster" data="{HEALEY}"/>
    <numeric name="urvm:thruster:vert" data="{HEALEY_BIG}"/>
  </custom>
</mujoco>
"""


@pytest.fixture(scope="module")
def desc():
    return URVM.from_mjcf(XML)


def test_the_description_is_general(desc):
    """The XML really exercises general frames (so the plant comparison below means something)."""
    assert desc.n_joints == 4 and desc.n_thrusters == 3 and desc.parents == (-1, 0, 1, 2, 0)
    assert [l.joint for l in desc.links] == ["revolute", "prismatic", "revolute", "revolute"]
    for l in desc.links:
        assert np.count_nonzero(np.abs(l.axis) > 1e-3) >= 2  # tilted: along no body axis
        assert abs(l.quat[0]) < 0.999  # rotated placement
    assert np.all(desc.vehicle.hydro.added_mass != 0) and np.all(desc.links[0].hydro.added_mass != 0)
    kinds = [type(b.hydro.drag).__name__ for b in desc.bodies]
    assert kinds == ["BoxDrag", "CylinderDrag", "BoxDrag", "CylinderDrag", "CylinderDrag"]
    assert desc.density == 1025.0 and desc.thrusters[2].params.k1 == 60.0
    assert desc.end_effector_body == 3
    j1, j2, _, pan = desc.links
    assert (j1.damping, j1.armature, j2.stiffness, j2.springref, j2.damping, pan.armature) == \
        (0.4, 0.01, 30.0, 0.05, 2.0, 0.005)


def _plant(backend, **kw):
    if backend == "native":
        ok, why = backends.native_available()
        if not ok:
            pytest.skip(f"native backend not available: {why}")
    return urvm_mj.Plant(XML, backend=backend, **kw)


@pytest.mark.parametrize("backend", ["python", "native"])
@pytest.mark.parametrize("fixed", [False, True])
def test_plant_equals_model(desc, backend, fixed):
    plant = _plant(backend, fixed_base=fixed)
    model = Model(desc, fixed_base=fixed)
    data = Data(model)
    # a current ramping up: at these times v_f and a_f are both non-zero
    current = Step((0.4, -0.3, 0.2), start=0.5, ramp=10.0)
    plant.set_current(current)
    # welded, the hull stays where the MJCF puts it (tilted): the model is told that pose
    hull = plant.model.body("hull").id
    pose = np.concatenate((plant.data.xpos[hull], rotation_to_euler(plant.data.xmat[hull].reshape(3, 3))))
    rng = np.random.default_rng(21)
    worst = 0.0
    for k in range(40):
        r = random_state(rng, 4, 3, fixed_base=fixed, prismatic=[1])
        t = float(rng.uniform(1.0, 9.0))
        plant.set_state(urvm_mj.State(t=t, eta=r.eta, nu=r.nu, q=r.q, qd=r.qd, omega=r.omega, ua=r.ua))
        s = urvm_mj.State(t=t, eta=pose if fixed else r.eta, nu=r.nu, q=r.q, qd=r.qd, omega=r.omega, ua=r.ua)
        tau, volt, wrench, _ = random_inputs(rng, 4, 3)
        wrench = None if fixed else wrench
        ref = plant.accelerations(tau=tau, voltage=volt, wrench=wrench)
        out = aba(model, data, s, tau=tau, voltage=volt, wrench=wrench, current=current)
        names = ("qdd", "omega_dot", "ua_dot") + (() if fixed else ("nu_dot",))
        for name in names:
            worst = max(
                worst, assert_close(getattr(out, name), getattr(ref, name), REL, f"{backend} {k} {name}")
            )
        assert_close(out.thrust, plant.thrust(), REL, f"{backend} {k} thrust")
        if k % 5 == 0:
            assert_close(out.coupling_wrench, plant.coupling_wrench(), REL, f"{backend} {k} coupling")
            for (R, p), b in zip(frames(model, s), [b.name for b in desc.bodies]):
                bid = plant.model.body(b).id
                np.testing.assert_allclose(p, plant.data.xpos[bid], atol=1e-12)
                np.testing.assert_allclose(R, plant.data.xmat[bid].reshape(3, 3), atol=1e-12)
            np.testing.assert_allclose(frames(model, s)[-1][1], plant.end_effector(), atol=1e-12)
    print(f"{backend} fixed={fixed}: worst relative error {worst:.1e}")


def test_rnea_inverts_aba_and_crba_solve_agrees_on_the_tree(desc):
    model = Model(desc)
    data = Data(model)
    rng = np.random.default_rng(22)
    for _ in range(10):
        s = random_state(rng, 4, 3, prismatic=[1])
        tau, volt, wrench, cur = random_inputs(rng, 4, 3)
        ee = rng.normal(size=6)
        out = aba(model, data, s, tau=tau, voltage=volt, wrench=wrench, current=cur, ee_wrench=ee)
        inv = rnea(model, data, s, out.nu_dot, out.qdd, current=cur, ee_wrench=ee)
        assert_close(inv.tau, tau, 1e-10, "rnea tau")
        assert_close(inv.wrench, wrench + desc.thruster_map() @ out.thrust, 1e-10, "rnea wrench")
        assert_close(inv.coupling_wrench, out.coupling_wrench, 1e-10, "rnea coupling")
        dense = dense_forward_dynamics(model, data, s, tau=tau, voltage=volt, wrench=wrench, current=cur)
        out = aba(model, data, s, tau=tau, voltage=volt, wrench=wrench, current=cur)
        for name in ("nu_dot", "qdd", "coupling_wrench"):
            assert_close(getattr(dense, name), getattr(out, name), 1e-10, f"dense {name}")
        H = crba(model, data, s)
        assert np.allclose(H, H.T, atol=1e-14) and np.linalg.eigvalsh(H)[0] > 0


def test_round_trip_through_to_mjcf(desc):
    """The general description written back to MJCF reads back equal, field by field."""
    again = URVM.from_mjcf(desc.to_mjcf())
    assert differences(again, desc, rtol=1e-12, atol=1e-15) == []
