<!--
  The 3-DOF arm on a floor. sim.arm.ArmWorld compiles this file and adds box
  obstacles through MjSpec. The floor collides with the moving links only
  (conaffinity bit 2, see arm3.xml), so goals below the floor are not reachable.
-->
<mujoco model="arm3_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast"/>
  <include file="../common/materials.xml"/>
  <include file="arm3.xml"/>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" contype="0" conaffinity="2" group="0"/>
    <camera name="three_quarter" mode="targetbody" target="upper_arm" pos="1.2 -1.2 1.0"/>
  </worldbody>
  <keyframe>
    <key name="home" qpos="0 0.6 1.2" qvel="0 0 0" ctrl="0 0.6 1.2"/>
  </keyframe>
</mujoco>
