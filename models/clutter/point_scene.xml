<!--
  The point-mass UAV of models/uav/uav.xml in the clutter task's workspace (sim.clutter).
  sim.clutter.vehicles adds, through MjSpec, the obstacle slots and three position
  actuators px, py, pz whose ctrl is the setpoint: force = kp (ctrl - q) - kd qdot
  (+ m g on z), the gains of sim.uav.control.UavControlConfig, so the PD runs inside
  mj_step and a control interval is one mujoco.rollout call. The force motors fx, fy,
  fz of uav.xml stay at ctrl 0.
  Floor: visual only, one cell below the workspace and in geom group 2, so that no ray
  (the sensor reads group 0, the obstacles) and no contact ever sees it.
  `hit`: MuJoCo's contact sensor on the vehicle body, read at every substep of a
  rollout: found > 0 and dist < 0 is a real contact with an obstacle.
-->
<mujoco model="clutter_point_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast"/>
  <include file="../common/materials.xml"/>
  <include file="../uav/uav.xml"/>
  <worldbody>
    <light name="sun" pos="3 3 8" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" pos="0 0 -0.25" material="floor" contype="0" conaffinity="0" group="2"/>
    <camera name="overview" pos="-2.5 -2.5 6.0" xyaxes="0.707 -0.707 0 0.45 0.45 0.77"/>
    <camera name="chase" mode="trackcom" pos="-1.2 -1.2 1.0" xyaxes="0.707 -0.707 0 0.35 0.35 0.87"/>
  </worldbody>
  <sensor>
    <contact name="hit" body1="uav" data="found dist" reduce="mindist" num="1"/>
  </sensor>
</mujoco>
