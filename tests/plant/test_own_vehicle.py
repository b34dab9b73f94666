"""A user's own annotated MJCF (not the thesis model) runs through the same layer, including a full
6x6 added-mass matrix with off-diagonal coupling applied exactly."""
import mujoco
import numpy as np

from urvm_mj import Plant
from urvm_mj.plant.plant import rigid_inertia

A = np.array([
    [40.0, 2.0, -3.0, 0.5, 4.0, -1.0],
    [2.0, 60.0, 1.0, -5.0, 0.3, 2.5],
    [-3.0, 1.0, 120.0, 0.8, -6.0, 0.2],
    [0.5, -5.0, 0.8, 3.0, 0.1, -0.2],
    [4.0, 0.3, -6.0, 0.1, 5.0, 0.4],
    [-1.0, 2.5, 0.2, -0.2, 0.4, 2.0],
])

XML = f"""
<mujoco model="my-rov">
  <option gravity="0 0 9.81"/>
  <default><geom contype="0" conaffinity="0"/></default>
  <worldbody>
    <body name="hull">
      <freejoint/>
      <inertial pos="0 0 0.02" mass="50" diaginertia="1.2 2.0 2.4"/>
      <geom type="box" size="0.4 0.3 0.15"/>
      <site name="t1" pos="-0.4 0 0"/>
      <body name="boom" pos="0.4 0 0.1">
        <joint name="j" type="hinge" axis="0 1 0"/>
        <inertial pos="0.2 0 0" mass="2" diaginertia="0.002 0.03 0.03"/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="t1" site="t1" dyntype="user" actdim="2" gaintype="fixed" gainprm="0" biastype="user"/>
  </actuator>
  <custom>
    <numeric name="urvm:hull:added_mass" data="{' '.join(map(str, A.ravel()))}"/>
    <numeric name="urvm:hull:displaced_mass" data="50"/>
    <numeric name="urvm:hull:buoyancy_center" data="0 0 -0.03"/>
    <numeric name="urvm:hull:drag_coef" data="1 1.1 1.2"/>
    <numeric name="urvm:boom:added_mass" data="0 2.8 2.8 0 0.04 0.04"/>
    <numeric name="urvm:boom:displaced_mass" data="2.2"/>
    <numeric name="urvm:boom:drag_coef" data="1.0"/>
    <numeric name="urvm:thruster"
             data="70.15 1133.2 17790 0.954 0.910 0.0381 2 0.5235987755982988 0.00445 1.75 1.2"/>
  </custom>
</mujoco>
"""


def test_full_added_mass_matrix_conserves_energy():
    p = Plant(XML, drag=False, buoyancy=False, gravity=False, thrusters=False)
    p.set_state(nu=[0.3, -0.2, 0.1, 0.4, -0.3, 0.6], q=[0.4], qd=[1.2])
    e0 = p.kinetic_energy()
    p.step(n=1000)
    assert abs(p.kinetic_energy() - e0) / e0 < 1e-9
    assert np.max(np.abs(p.state.nu - [0.3, -0.2, 0.1, 0.4, -0.3, 0.6])) > 1e-2


def test_full_added_mass_is_in_the_mass_matrix():
    """At rest with gravity and drag off, qacc solves sum_b J_b^T (M_RB,b + M_A,b) J_b qacc = J_0^T w:
    built here by hand from MuJoCo's body Jacobians, against what the plant's dynamics give."""
    p = Plant(XML, drag=False, buoyancy=False, gravity=False, thrusters=False)
    w = np.array([10.0, -4.0, 3.0, 1.0, -2.0, 0.5])     # at the hull CoM (0, 0, 0.02)
    p.accelerations(wrench=w, tau=[0.0])
    m, d = p.model, p.data

    def body_jacobian(b):
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacBody(m, d, jp, jr, b)
        R = d.xmat[b].reshape(3, 3)
        return np.vstack((R.T @ jp, R.T @ jr))

    Mtot = np.zeros((m.nv, m.nv))
    for b, MA in ((1, A), (2, np.diag([0, 2.8, 2.8, 0, 0.04, 0.04]))):
        J = body_jacobian(b)
        Mtot += J.T @ (rigid_inertia(m, b) + MA) @ J
    c = m.body_ipos[1]
    w_origin = np.r_[w[:3], w[3:] + np.cross(c, w[:3])]
    qacc = np.linalg.solve(Mtot, body_jacobian(1).T @ w_origin)
    np.testing.assert_allclose(d.qacc, qacc, rtol=1e-10, atol=1e-12)


def test_neutral_buoyancy_of_own_vehicle_holds_depth():
    p = Plant(XML, thrusters=False)
    p.step(n=500)
    assert abs(p.state.eta[2]) < 1e-3   # 52 kg displaced against 52 kg: only the small righting motion
