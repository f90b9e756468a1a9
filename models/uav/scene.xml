<!--
  The UAV in an empty 3 m workspace. sim.world builds task scenes from this file
  and adds the obstacles of a Scene through MjSpec. The floor is visual only:
  altitude is bounded by the workspace, not by a contact.
-->
<mujoco model="uav_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast"/>
  <include file="../common/materials.xml"/>
  <include file="uav.xml"/>
  <worldbody>
    <light name="sun" pos="1.5 1.5 6" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" contype="0" conaffinity="0" group="0"/>
    <camera name="three_quarter" mode="targetbody" target="uav" pos="-2.2 -2.6 3.8"/>
  </worldbody>
  <keyframe>
    <key name="hover" qpos="1.5 1.5 1.5" qvel="0 0 0" ctrl="0 0 4.905"/>
  </keyframe>
</mujoco>
