<!--
  The cart-pole above a floor (visual only). Keyframe `upright`: cart at x = 0,
  pole vertical, at rest; the task starts near it.
-->
<mujoco model="cartpole_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast"/>
  <include file="../common/materials.xml"/>
  <include file="cartpole.xml"/>
  <worldbody>
    <light name="sun" pos="0 0 5" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" contype="0" conaffinity="0" group="0"/>
    <camera name="side" mode="trackcom" pos="0 -4 1.5" xyaxes="1 0 0 0 0.2 1"/>
  </worldbody>
  <keyframe>
    <key name="upright" qpos="0 0" qvel="0 0" ctrl="0"/>
  </keyframe>
</mujoco>
