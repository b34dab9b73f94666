<!--
  BlueROV2 + Reach Alpha 5 as run free-floating (thrusters off) in the Hinsdale 2023 pool trials
  (Oregon State University; data and the authors' model: hkolano/UVMS-SysID-with-EAs @ 18d9b2f,
  MIT, (c) 2023 Hannah Kolano; urvm_mj/data/hinsdale-2023/LICENSE). Every number, its source and
  the z-up -> z-down conversion: docs/platform.md; derivation: urvm_mj/data/hinsdale-2023/derive_mjcf.py.

  Frames: world z down (gravity +9.81 along z). Vehicle body frame = the authors' `vehicle_frame`
  origin (the mocap body origin) turned from their FLU (x forward, y port, z up) to FRD with
  C = diag(1, -1, -1): points p' = C p, inertia C I C. roll' = roll, pitch' = -pitch, yaw' = -yaw.
  The arm links keep the URDF (blue_rov_hardware_fixedjaw.urdf) link frames verbatim: the shoulder
  body is mounted with quat = C (0 1 0 0), so joint angles, link CoMs, inertias, CoBs and geoms
  are the URDF's own. Logged encoder angles map to q as
      base = axis_e - 3.07, shoulder = axis_d, elbow = axis_c, wrist = axis_b - 2.879 (MAIN:115-118).
  The jaw is fixed (merged into the wrist), as in the authors' validation runs.

  Weight and buoyancy: the authors apply point weights and buoyancies (vehicle, ballast weights,
  DVL, bracket, foams, arm base) fixed to the vehicle; their exact parallel-force resultants are
  used here: the vehicle's rigid mass is their total weight / g at the weight resultant (so MuJoCo's
  gravity is their weight force), its displaced mass their total buoyancy / g at the buoyancy
  resultant. Added mass is separate (6x6 annotations), not lumped into the masses as in their URDF.
  No thrusters: the trials are thrusters-off.
-->
<mujoco model="bluerov2-alpha5-hinsdale2023">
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
      <!-- frame 14.004 kg (URDF inertia diag(0.228, 0.381, 0.4185) about its CoM) + arm base 0.341 kg -->
      <inertial pos="-0.004721571278 -0.001580101374 0.005592263406" mass="14.34484301733"
                fullinertia="0.2329195767 0.3966365832 0.4389308905 -0.007498398038 0.0003616223671 0.0003138947246"/>
      <!-- the 0.4571 x 0.3381 x 0.254 m box of HW:57-59: the drag body -->
      <geom name="hull" type="box" size="0.22855 0.16905 0.127" rgba="0.15 0.35 0.8 0.6"/>
      <geom name="arm_base" type="cylinder" fromto="0.25 0.10965 -0.005 0.1 0.10965 -0.005" size="0.02"
            rgba="0.2 0.2 0.2 1"/>
      <site name="imu" pos="0 0 0" size="0.01"/>

      <!-- joint 5 (axis E, "base"): mount (0.25, -0.10965, 0.005) FLU, rpy 0 -->
      <body name="shoulder" pos="0.25 0.10965 -0.005" quat="0 1 0 0">
        <joint name="base" type="hinge" axis="0 0 1"/>
        <inertial pos="0.005 -0.001 0.016" mass="0.194"
                  fullinertia="0.000196 0.00022 6.7e-05 5e-06 5.4e-05 3e-06"/>
        <geom name="shoulder" type="cylinder" fromto="0 0 -0.023 0 0 0.043" size="0.02" rgba="0.3 0.3 0.3 1"/>
        <!-- joint 4 (axis D, "shoulder"): xyz (0.020, 0, 0.046), rpy (1.57075, 1.3, 0) -->
        <body name="upperarm" pos="0.02 0 0.046" quat="0.5629292912 0.5629032131 0.4279413236 -0.4279214989">
          <joint name="shoulder" type="hinge" axis="0 0 1"/>
          <inertial pos="0.073 0 0" mass="0.429"
                    fullinertia="8.7e-05 0.004906 0.004929 -7.6e-05 -1e-05 0"/>
          <geom name="upperarm" type="cylinder" size="0.02" rgba="0.3 0.3 0.3 1"
                fromto="0.005141133261 0.01939042874 -3.358692629e-06 0.1448588667 -0.01939042874 3.358692629e-06"/>
          <!-- joint 3 (axis C, "elbow"): xyz (0.15, 0, 0), rpy (3.1415, 0, 1.3) -->
          <body name="forearm" pos="0.15 0 0" quat="3.688001121e-05 0.7960837977 0.6051864051 2.803634619e-05">
            <joint name="elbow" type="hinge" axis="0 0 1"/>
            <inertial pos="0.017 -0.026 -0.002" mass="0.115"
                      fullinertia="0.000127 6.2e-05 0.000163 -6.1e-05 -1e-06 0"/>
            <geom name="forearm" type="cylinder" fromto="0 0 -0.02 0 0 0.02" size="0.02" rgba="0.3 0.3 0.3 1"/>
            <!-- joint 2 (axis B, "wrist"): xyz (0.020, 0, 0), rpy (-1.57075, 0, 0); wrist + fixed jaw -->
            <body name="wrist" pos="0.02 0 0" quat="0.70712316 -0.707090402 0 0">
              <joint name="wrist" type="hinge" axis="0 0 1"/>
              <inertial pos="0 0 -0.1100105398" mass="0.3829969419"
                        fullinertia="0.006886 0.006913 0.000112 -2e-06 -4e-06 -2.4e-05"/>
              <geom name="wrist" type="cylinder" fromto="0 0 -0.14 0 0 0" size="0.02" rgba="0.3 0.3 0.3 1"/>
              <geom name="jaw1" type="box" pos="0.015 0 -0.235" size="0.005 0.015 0.045" rgba="0.6 0.6 0.6 1"/>
              <geom name="jaw2" type="box" pos="-0.015 0 -0.235" size="0.005 0.015 0.045" rgba="0.6 0.6 0.6 1"/>
              <site name="end_effector" pos="0 0 -0.19" group="0" size="0.01" rgba="1 0 0 1"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Joint torques (the servo's output), N m -->
    <motor name="tau_base" joint="base"/>
    <motor name="tau_shoulder" joint="shoulder"/>
    <motor name="tau_elbow" joint="elbow"/>
    <motor name="tau_wrist" joint="wrist"/>
  </actuator>

  <custom>
    <numeric name="urvm:fluid:density" data="997"/>

    <!-- Vehicle. Added mass: Wu (2018) BlueROV2 set [X Y Z K M N] at the vehicle origin. -->
    <numeric name="urvm:vehicle:added_mass" data="5.5 12.7 14.57 0.12 0.12 0.12"/>
    <!-- total buoyancy 147.6301 N / g (vehicle 13.082 g, foams 8.46 + 8.86 N, arm base 1.9757 N) -->
    <numeric name="urvm:vehicle:displaced_mass" data="15.04893986"/>
    <numeric name="urvm:vehicle:buoyancy_center" data="0.008774782785 0.001845759808 -0.02058035184"/>
    <!-- Quadratic drag = Wu's X_u|u| 18.18, Y_v|v| 21.66, Z_w|w| 36.99 (translation: 1/2 rho A C)
         and K_p|p| = M_q|q| = N_r|r| = 1.55 (rotation, eq 4.9 on the box): the components the names
         intend, not the authors' swapped use (PARAMETERS.md section 6). Their linear terms cannot be
         annotated (no linear drag in our law): omitted, docs/platform.md. -->
    <numeric name="urvm:vehicle:drag_coef" data="0.4246682855 0.3742384035 0.4801343489"/>
    <numeric name="urvm:vehicle:rot_drag_coef"
             data="0 12.63379035 12.63379035  6.154265372 0 6.154265372  6.90592368 6.90592368 0"/>

    <!-- Links: slender-cylinder added mass (rho pi r^2 L across the axis) of the URDF collision
         cylinder moved to the link frame origin (36 numbers, Fossen order); buoyancy from the
         authors' volumes (AL:27-38); strip drag C_D = 1.1 on the same cylinder. -->
    <numeric name="urvm:shoulder:added_mass" data="0.08268923192 0 0 0 0.0008268923192 0 0 0.08268923192 0 -0.0008268923192 0 0 0 0 0 0 0 0 0 -0.0008268923192 0 3.828511438e-05 0 0 0.0008268923192 0 0 0 3.828511438e-05 0 0 0 0 0 0 0"/>
    <numeric name="urvm:shoulder:displaced_mass" data="0.01795107034"/>
    <numeric name="urvm:shoulder:buoyancy_center" data="-0.001 -0.003 0.032"/>
    <numeric name="urvm:shoulder:drag_coef" data="1.1"/>
    <numeric name="urvm:upperarm:added_mass" data="0.01299486727 0.04681725639 -8.109401606e-06 0 6.082051205e-07 0.00351129423 0.04681725639 0.1686708699 2.250892139e-06 0 -1.688169104e-07 0.01265031524 -8.109401606e-06 2.250892139e-06 0.1816657364 0 -0.01362493023 1.688169104e-07 0 0 0 2.276809037e-05 8.202773464e-05 -1.42083474e-08 6.082051205e-07 -1.688169104e-07 -0.01362493023 8.202773464e-05 0.001317395187 -8.717517678e-09 0.00351129423 0.01265031524 1.688169104e-07 -1.42083474e-08 -8.717517678e-09 0.001267067152"/>
    <numeric name="urvm:upperarm:displaced_mass" data="0.2023955148"/>
    <numeric name="urvm:upperarm:buoyancy_center" data="0.073 0 -0.002"/>
    <numeric name="urvm:upperarm:drag_coef" data="1.1"/>
    <numeric name="urvm:forearm:added_mass" data="0.05011468601 0 0 0 0 0 0 0.05011468601 0 0 0 0 0 0 0 0 0 0 0 0 0 6.681958135e-06 0 0 0 0 0 0 6.681958135e-06 0 0 0 0 0 0 0"/>
    <numeric name="urvm:forearm:displaced_mass" data="0.0249235474"/>
    <numeric name="urvm:forearm:buoyancy_center" data="0.003 0.001 -0.017"/>
    <numeric name="urvm:forearm:drag_coef" data="1.1"/>
    <numeric name="urvm:wrist:added_mass" data="0.175401401 0 0 0 -0.01227809807 0 0 0.175401401 0 0.01227809807 0 0 0 0 0 0 0 0 0 0.01227809807 0 0.00114595582 0 0 -0.01227809807 0 0 0 0.00114595582 0 0 0 0 0 0 0"/>
    <numeric name="urvm:wrist:displaced_mass" data="0.1744750255"/>
    <numeric name="urvm:wrist:buoyancy_center" data="0 0 -0.1085136714"/>
    <numeric name="urvm:wrist:drag_coef" data="1.1"/>
  </custom>
</mujoco>
