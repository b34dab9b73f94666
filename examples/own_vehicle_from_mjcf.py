"""Your own vehicle from MJCF: a small box vehicle with a one-link arm and two surge thrusters,
annotated with ``urvm:`` custom data (docs/own-vehicle.md), run in the plant and read into the
controller's own model, which must agree with the plant on the same state.

    python examples/own_vehicle_from_mjcf.py [--duration SECONDS]
"""
import argparse

import numpy as np

import urvm_mj
from urvm_mj.model import Data, Model, aba

MJCF = """
<mujoco model="my-vehicle">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 9.81" density="0" viscosity="0">
    <flag contact="disable"/>
  </option>
  <default><geom contype="0" conaffinity="0" density="0"/></default>
  <worldbody>
    <body name="hull">
      <freejoint name="hull"/>
      <inertial pos="0 0 0" mass="20" diaginertia="0.3 0.5 0.6"/>
      <geom name="hull" type="box" size="0.25 0.18 0.08"/>
      <site name="port" pos="-0.25 -0.12 0"/>
      <site name="stbd" pos="-0.25 0.12 0"/>
      <body name="arm" pos="0.25 0 0.05">
        <joint name="shoulder" type="hinge" axis="0 1 0"/>
        <inertial pos="0.12 0 0" mass="0.8" diaginertia="0.0004 0.004 0.004"/>
        <geom name="arm" type="cylinder" fromto="0 0 0 0.25 0 0" size="0.03"/>
        <site name="end_effector" pos="0.25 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="shoulder" joint="shoulder"/>
    <general name="port" site="port" dyntype="user" actdim="2" gaintype="fixed" gainprm="0" biastype="user"/>
    <general name="stbd" site="stbd" dyntype="user" actdim="2" gaintype="fixed" gainprm="0" biastype="user"/>
  </actuator>
  <custom>
    <numeric name="urvm:fluid:density" data="998"/>
    <numeric name="urvm:hull:added_mass" data="8 12 40 0.5 0.9 0.2"/>
    <numeric name="urvm:hull:displaced_mass" data="20.4"/>
    <numeric name="urvm:hull:buoyancy_center" data="0 0 -0.02"/>
    <numeric name="urvm:hull:drag_coef" data="1.0 1.1 1.2"/>
    <numeric name="urvm:hull:rot_drag_coef" data="0 2 2  2 0 2  2 2 0"/>
    <numeric name="urvm:arm:added_mass" data="0 0.7 0.7 0 0.015 0.015"/>
    <numeric name="urvm:arm:displaced_mass" data="0.7"/>
    <numeric name="urvm:arm:drag_coef" data="1.1"/>
    <!-- Healey parameters (HealeyParams.ORDER): the thesis thrusters -->
    <numeric name="urvm:thruster" data="70.15 1133.2 17790 0.954 0.910 0.0381 2 0.5236 0.00445 1.75 1.2"/>
  </custom>
</mujoco>
"""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=5.0, help="simulated seconds (default 5)")
    args = ap.parse_args(argv)

    plant = urvm_mj.Plant(MJCF)                      # MuJoCo + the hydrodynamic layer of these annotations
    desc = urvm_mj.URVM.from_mjcf(MJCF)              # the same annotations, as the controller's description
    print(f"{desc.n_joints} joint(s), thrusters {[t.name for t in desc.thrusters]}, "
          f"rigid + displaced mass {desc.vehicle.mass:.1f} / {desc.vehicle.hydro.displaced_mass:.1f} kg")

    n = max(1, round(args.duration / plant.timestep))
    s = plant.step(tau=[0.05], voltage=[6.0, 4.0], n=n)   # the arm swings; unequal thrust turns the hull
    print(f"after {s.t:.2f} s: eta = {np.round(s.eta, 4)}, q = {np.round(s.q, 4)}")

    # the controller's own model (ABA, thesis ch. 5) at the plant's state and inputs predicts the
    # plant's accelerations: two formulations of the same annotations
    model = Model(desc)
    pred = aba(model, Data(model), plant.state, tau=[0.05], voltage=[6.0, 4.0])
    ref = plant.accelerations(tau=[0.05], voltage=[6.0, 4.0])
    diff = max(np.max(np.abs(pred.nu_dot - ref.nu_dot)), np.max(np.abs(pred.qdd - ref.qdd)))
    print(f"ABA vs MuJoCo accelerations: largest difference {diff:.1e}")
    assert diff < 1e-8, diff

if __name__ == "__main__":
    main()
