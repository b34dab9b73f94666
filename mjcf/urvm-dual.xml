<!--
  The thesis URVM with two arms (thesis 3.7, Figure 1.1): the vehicle of mjcf/urvm.xml (Appendix E,
  Table 5.1: a 0.596 x 0.444 x 0.154 m box, four thrusters) carrying two copies of its
  R-perp-R-par-R arm of three 0.298 m cylindrical links. The thesis gives no placement for the
  second arm: both arms hang from the front face (x = 0.298 m, z = 0, as the single arm does),
  0.15 m to port and to starboard of the centre line (assumption A38 of docs/assumptions.md),
  so the two vertical first joints are 0.30 m apart and the links (radius 0.0327 m) clear each
  other at q = 0. Joints, bodies and sites carry the prefix port_ / stbd_.

  Frames: world z points down (gravity +9.81 along z), as in marine practice.
  Vehicle body frame {0} at its centre of mass: x forward, y starboard, z down.
  Each link body frame IS its modified-DH frame (Craig): origin on the joint axis,
  z along the joint axis, x toward the next joint, so the thesis' link-frame
  parameters (CoM, buoyancy centre, added mass at the joint) apply as written.

  Every hydrodynamic and thruster parameter the plant uses is read from the
  <custom> section below (names "urvm:<body>:<field>", vectors in Fossen order,
  linear first: [X Y Z K M N]); see README "Annotating your own vehicle".
-->
<mujoco model="urvm-thesis-dual-arm">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 9.81" density="0" viscosity="0">
    <flag contact="disable"/>
  </option>

  <default>
    <geom contype="0" conaffinity="0" density="0"/>
    <site group="3"/>
  </default>

  <visual>
    <global azimuth="135" elevation="-25"/>
  </visual>

  <worldbody>
    <light pos="0 0 -3" dir="0 0 1"/>
    <body name="vehicle" pos="0 0 0">
      <freejoint name="vehicle"/>
      <inertial pos="0 0 0" mass="32" diaginertia="0.498 0.878 1.254"/>
      <geom name="hull" type="box" size="0.298 0.222 0.077" rgba="0.95 0.75 0.1 1"/>
      <!-- Thrusters: the thrust axis is the site's x axis (actuator gear 1 0 0).
           Two surge thrusters (differential for yaw), two through-hull sway thrusters. -->
      <site name="surge_port" pos="-0.25 -0.15 0"/>
      <site name="surge_stbd" pos="-0.25 0.15 0"/>
      <site name="sway_fwd" pos="0.2 0 0" quat="0.7071067811865476 0 0 0.7071067811865476"/>
      <site name="sway_aft" pos="-0.2 0 0" quat="0.7071067811865476 0 0 0.7071067811865476"/>
      <geom name="surge_port_housing" type="cylinder" pos="-0.33 -0.15 0" zaxis="1 0 0" size="0.038 0.05" rgba="0.2 0.2 0.2 1"/>
      <geom name="surge_stbd_housing" type="cylinder" pos="-0.33 0.15 0" zaxis="1 0 0" size="0.038 0.05" rgba="0.2 0.2 0.2 1"/>
      <geom name="sway_fwd_housing" type="cylinder" pos="0.2 0 0" zaxis="0 1 0" size="0.038 0.225" rgba="0.2 0.2 0.2 0.6"/>
      <geom name="sway_aft_housing" type="cylinder" pos="-0.2 0 0" zaxis="0 1 0" size="0.038 0.225" rgba="0.2 0.2 0.2 0.6"/>

      <!-- Port (left) arm, link 1: alpha0 = 0, a0 = 0.298, d = 0, mounted 0.15 m to port
           of the centre line on the front face; theta1 = port_q1 (joint axis = vehicle z0). -->
      <body name="port_link1" pos="0.298 -0.15 0">
        <joint name="port_q1" type="hinge" axis="0 0 1"/>
        <!-- Thesis: m = 1 kg, CoM 0.11 m along x, inertia diag(0, 0.0137, 0.0137) about the joint.
             About the CoM: 0.0137 - 1*0.11^2 = 0.0016; axial 0 is not a rigid body, so we use the
             solid cylinder's 1/2 m r^2 = 5.35e-4 (r = 0.0327 m, assumptions A8, A9). -->
        <inertial pos="0.11 0 0" mass="1" diaginertia="0.000535 0.0016 0.0016"/>
        <geom name="port_link1" type="cylinder" fromto="0 0 0 0.298 0 0" size="0.0327" rgba="0.3 0.5 0.9 1"/>
        <!-- Link 2: alpha1 = -pi/2, a1 = 0.298, theta2 = q2 (joint 2 horizontal). -->
        <body name="port_link2" pos="0.298 0 0" quat="0.7071067811865476 -0.7071067811865476 0 0">
          <joint name="port_q2" type="hinge" axis="0 0 1"/>
          <inertial pos="0.11 0 0" mass="1" diaginertia="0.000535 0.0016 0.0016"/>
          <geom name="port_link2" type="cylinder" fromto="0 0 0 0.298 0 0" size="0.0327" rgba="0.3 0.7 0.5 1"/>
          <!-- Link 3: alpha2 = 0, a2 = 0.298, theta3 = q3 (parallel to joint 2). -->
          <body name="port_link3" pos="0.298 0 0">
            <joint name="port_q3" type="hinge" axis="0 0 1"/>
            <inertial pos="0.11 0 0" mass="1" diaginertia="0.000535 0.0016 0.0016"/>
            <geom name="port_link3" type="cylinder" fromto="0 0 0 0.298 0 0" size="0.0327" rgba="0.8 0.3 0.3 1"/>
            <site name="port_end_effector" pos="0.298 0 0" group="0" size="0.015" rgba="1 0 0 1"/>
          </body>
        </body>
      </body>
      <!-- Starboard (right) arm, link 1: alpha0 = 0, a0 = 0.298, d = 0, mounted 0.15 m to stbd
           of the centre line on the front face; theta1 = stbd_q1 (joint axis = vehicle z0). -->
      <body name="stbd_link1" pos="0.298 0.15 0">
        <joint name="stbd_q1" type="hinge" axis="0 0 1"/>
        <!-- Thesis: m = 1 kg, CoM 0.11 m along x, inertia diag(0, 0.0137, 0.0137) about the joint.
             About the CoM: 0.0137 - 1*0.11^2 = 0.0016; axial 0 is not a rigid body, so we use the
             solid cylinder's 1/2 m r^2 = 5.35e-4 (r = 0.0327 m, assumptions A8, A9). -->
        <inertial pos="0.11 0 0" mass="1" diaginertia="0.000535 0.0016 0.0016"/>
        <geom name="stbd_link1" type="cylinder" fromto="0 0 0 0.298 0 0" size="0.0327" rgba="0.3 0.5 0.9 1"/>
        <!-- Link 2: alpha1 = -pi/2, a1 = 0.298, theta2 = q2 (joint 2 horizontal). -->
        <body name="stbd_link2" pos="0.298 0 0" quat="0.7071067811865476 -0.7071067811865476 0 0">
          <joint name="stbd_q2" type="hinge" axis="0 0 1"/>
          <inertial pos="0.11 0 0" mass="1" diaginertia="0.000535 0.0016 0.0016"/>
          <geom name="stbd_link2" type="cylinder" fromto="0 0 0 0.298 0 0" size="0.0327" rgba="0.3 0.7 0.5 1"/>
          <!-- Link 3: alpha2 = 0, a2 = 0.298, theta3 = q3 (parallel to joint 2). -->
          <body name="stbd_link3" pos="0.298 0 0">
            <joint name="stbd_q3" type="hinge" axis="0 0 1"/>
            <inertial pos="0.11 0 0" mass="1" diaginertia="0.000535 0.0016 0.0016"/>
            <geom name="stbd_link3" type="cylinder" fromto="0 0 0 0.298 0 0" size="0.0327" rgba="0.8 0.3 0.3 1"/>
            <site name="stbd_end_effector" pos="0.298 0 0" group="0" size="0.015" rgba="1 0 0 1"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Joint torques of the pilot (thesis tau), N m. -->
    <motor name="port_tau1" joint="port_q1"/>
    <motor name="port_tau2" joint="port_q2"/>
    <motor name="port_tau3" joint="port_q3"/>
    <motor name="stbd_tau1" joint="stbd_q1"/>
    <motor name="stbd_tau2" joint="stbd_q2"/>
    <motor name="stbd_tau3" joint="stbd_q3"/>
    <!-- Healey thrusters: ctrl = armature voltage (V); act = [Omega (rad/s), u_a (m/s)],
         integrated by MuJoCo's own integrator; force = thrust along the site x axis. -->
    <general name="surge_port" site="surge_port" dyntype="user" actdim="2" gaintype="fixed" gainprm="0" biastype="user"/>
    <general name="surge_stbd" site="surge_stbd" dyntype="user" actdim="2" gaintype="fixed" gainprm="0" biastype="user"/>
    <general name="sway_fwd" site="sway_fwd" dyntype="user" actdim="2" gaintype="fixed" gainprm="0" biastype="user"/>
    <general name="sway_aft" site="sway_aft" dyntype="user" actdim="2" gaintype="fixed" gainprm="0" biastype="user"/>
  </actuator>

  <custom>
    <!-- Fluid. Gravity is MuJoCo's own <option gravity>. -->
    <numeric name="urvm:fluid:density" data="998"/>

    <!-- Vehicle (Appendix E.1). Added mass in Fossen order [X Y Z K M N]: 6 numbers =
         diagonal, 36 = full symmetric matrix (row-major). -->
    <numeric name="urvm:vehicle:added_mass" data="16.54 18 115.8 2.654 3.438 0.249"/>
    <numeric name="urvm:vehicle:displaced_mass" data="32"/>
    <numeric name="urvm:vehicle:buoyancy_center" data="0 0 -0.0254"/>
    <!-- Quadratic drag (eq 4.8): coefficients and frontal areas per body axis x y z.
         A_y0 read as 0.085 m^2 and heave A_z0 = L W with C = 1.07 (assumption A6). -->
    <numeric name="urvm:vehicle:drag_coef" data="1.07 1.07 1.07"/>
    <numeric name="urvm:vehicle:drag_area" data="0.061 0.085 0.2646"/>
    <!-- Rotational strip drag (eq 4.9): row j = rotation about axis j, column k = faces whose
         normal is axis k (assumption A7; mapping in README "Model assumptions"). -->
    <numeric name="urvm:vehicle:rot_drag_coef" data="0 2.646 2.093  2.046 0 2.205  2.646 1.555 0"/>

    <!-- Links (Appendix E.2), added mass at the joint (link frame origin), Fossen order. -->
    <numeric name="urvm:port_link1:added_mass" data="0 0.1078 0.1078 0 0.0017 0.0017"/>
    <numeric name="urvm:port_link1:displaced_mass" data="1"/>
    <numeric name="urvm:port_link1:buoyancy_center" data="0.11 0 0"/>
    <numeric name="urvm:port_link1:drag_coef" data="1.1"/>
    <numeric name="urvm:port_link2:added_mass" data="0 0.1078 0.1078 0 0.0017 0.0017"/>
    <numeric name="urvm:port_link2:displaced_mass" data="1"/>
    <numeric name="urvm:port_link2:buoyancy_center" data="0.11 0 0"/>
    <numeric name="urvm:port_link2:drag_coef" data="1.1"/>
    <numeric name="urvm:port_link3:added_mass" data="0 0.1078 0.1078 0 0.0017 0.0017"/>
    <numeric name="urvm:port_link3:displaced_mass" data="1"/>
    <numeric name="urvm:port_link3:buoyancy_center" data="0.11 0 0"/>
    <numeric name="urvm:port_link3:drag_coef" data="1.1"/>

    <numeric name="urvm:stbd_link1:added_mass" data="0 0.1078 0.1078 0 0.0017 0.0017"/>
    <numeric name="urvm:stbd_link1:displaced_mass" data="1"/>
    <numeric name="urvm:stbd_link1:buoyancy_center" data="0.11 0 0"/>
    <numeric name="urvm:stbd_link1:drag_coef" data="1.1"/>
    <numeric name="urvm:stbd_link2:added_mass" data="0 0.1078 0.1078 0 0.0017 0.0017"/>
    <numeric name="urvm:stbd_link2:displaced_mass" data="1"/>
    <numeric name="urvm:stbd_link2:buoyancy_center" data="0.11 0 0"/>
    <numeric name="urvm:stbd_link2:drag_coef" data="1.1"/>
    <numeric name="urvm:stbd_link3:added_mass" data="0 0.1078 0.1078 0 0.0017 0.0017"/>
    <numeric name="urvm:stbd_link3:displaced_mass" data="1"/>
    <numeric name="urvm:stbd_link3:buoyancy_center" data="0.11 0 0"/>
    <numeric name="urvm:stbd_link3:drag_coef" data="1.1"/>

    <!-- Healey thruster parameters (Appendix E.3), for every thruster actuator without its own
         "urvm:thruster:<name>" entry. Order:
         k1 k2 kh k3 k4 prop_radius gear_ratio pitch tunnel_area cL_max cD_max -->
    <numeric name="urvm:thruster" data="70.15 1133.2 17790 0.954 0.910 0.0381 2 0.5235987755982988 0.00445 1.75 1.2"/>
  </custom>
</mujoco>
