<!--
  The Crazyflie-class quadrotor (quadrotor.xml) in an empty 3 m workspace, the
  quadrotor's twin of models/uav/scene.xml: sim.quadrotor builds task scenes from
  this file and adds a Scene's obstacles through MjSpec. The floor is visual only
  (conaffinity 0) unless a flight takes off from it: sim.replay_quadrotor sets its
  conaffinity to 1 for those (compiled with the world body's bits already set by
  the obstacle slots, so the broadphase sees the change).
  `hover` keyframe: at rest at the workspace centre, each rotor at m g / 4
  = 0.027 * 9.81 / 4 = 0.0662175 N (a known answer for the tests).
-->
<mujoco model="quadrotor_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast"/>
  <include file="../common/materials.xml"/>
  <include file="quadrotor.xml"/>
  <worldbody>
    <light name="sun" pos="1.5 1.5 6" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" contype="0" conaffinity="0" group="0"/>
    <camera name="three_quarter" mode="targetbody" target="quadrotor" pos="-2.2 -2.6 3.8"/>
    <camera name="chase" mode="trackcom" pos="-0.35 -0.35 0.25" xyaxes="0.707 -0.707 0 0.3 0.3 0.9"/>
  </worldbody>
  <keyframe>
    <key name="hover" qpos="1.5 1.5 1.5 1 0 0 0" qvel="0 0 0 0 0 0" ctrl="0.0662175 0.0662175 0.0662175 0.0662175"/>
  </keyframe>
</mujoco>
