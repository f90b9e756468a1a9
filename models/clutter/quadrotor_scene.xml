<!--
  The Crazyflie-class quadrotor of models/quadrotor/quadrotor.xml in the clutter task's
  workspace (sim.clutter): the quadrotor's twin of point_scene.xml. sim.clutter.vehicles
  adds the obstacle slots through MjSpec; the SE(3) controller of sim.quadrotor sets
  the four rotor thrusts.
  Floor: visual only, one cell below the workspace, geom group 2 (no ray, no contact).
  `hit`: MuJoCo's contact sensor on the vehicle body, read at every substep of a rollout.
-->
<mujoco model="clutter_quadrotor_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast"/>
  <include file="../common/materials.xml"/>
  <include file="../quadrotor/quadrotor.xml"/>
  <worldbody>
    <light name="sun" pos="3 3 8" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" pos="0 0 -0.25" material="floor" contype="0" conaffinity="0" group="2"/>
    <camera name="overview" pos="-2.5 -2.5 6.0" xyaxes="0.707 -0.707 0 0.45 0.45 0.77"/>
    <camera name="chase" mode="trackcom" pos="-0.5 -0.5 0.35" xyaxes="0.707 -0.707 0 0.3 0.3 0.9"/>
  </worldbody>
  <sensor>
    <contact name="hit" body1="quadrotor" data="found dist" reduce="mindist" num="1"/>
  </sensor>
</mujoco>
