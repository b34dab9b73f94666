<!--
  The thesis URVM (urvm.xml, included, not copied) with the urvm.hydro MuJoCo engine plugin
  declared, for MuJoCo's own tools: the viewer and `simulate` then see the wet vehicle (exact added
  mass, strip drag, buoyancy, Healey thrusters driven by the actuator sliders, in volts).

    python -m urvm_mj.native.viewer                  # MuJoCo's viewer, plugin loaded
    python -m urvm_mj.native.viewer --current 0.5 0 0
    simulate urvm-native.xml                         # C simulate: put the plugin library
                                                     # (urvm_mj/native/_urvm_hydro*.so) in simulate's
                                                     # mujoco_plugin/ folder first

  All parameters are urvm.xml's <custom> annotations; the config keys only switch terms off.
  urvm_mj.Plant(backend="python") on this file removes the plugin instance (no double forces).
-->
<mujoco model="urvm-thesis-native">
  <include file="urvm.xml"/>
  <extension>
    <plugin plugin="urvm.hydro">
      <instance name="urvm">
        <config key="added_mass" value="true"/>
        <config key="drag" value="true"/>
        <config key="buoyancy" value="true"/>
        <config key="thrusters" value="true"/>
        <config key="gauss_points" value="16"/>
      </instance>
    </plugin>
  </extension>
</mujoco>
