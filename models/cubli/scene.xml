<!--
  The one-wheel Cubli resting on a face on a floor. Keyframe `rest`: cube at the
  origin, on its -z face, wheel still. `spinning`: the same with the wheel at
  -350 rad/s, so that braking tips it onto its +y neighbour face.
-->
<mujoco model="cubli_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast" cone="elliptic"/>
  <include file="../common/materials.xml"/>
  <include file="cubli.xml"/>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" contype="1" conaffinity="1" friction="1.5 0.005 0.0001" group="0"/>
    <camera name="side" mode="trackcom" pos="1.0 0 0.3" xyaxes="0 1 0 -0.25 0 1"/>
  </worldbody>
  <keyframe>
    <key name="rest" qpos="0 0 0.075 1 0 0 0 0" qvel="0 0 0 0 0 0 0" ctrl="0 0"/>
    <key name="spinning" qpos="0 0 0.075 1 0 0 0 0" qvel="0 0 0 0 0 0 -350" ctrl="-350 0"/>
  </keyframe>
</mujoco>
