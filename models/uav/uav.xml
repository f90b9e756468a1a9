<!--
  Point-mass UAV: a sphere on x/y/z slide joints driven by three force actuators.
  Mass 0.5 kg (a small quadrotor), radius 0.05 m. Gravity acts on it, so holding
  still needs an upward force of m*g = 0.5 * 9.81 = 4.905 N on the z actuator:
  that is the `hover` keyframe in scene.xml (a known answer for the tests).
  Collision bits: the UAV geom has contype 1 and conaffinity 0, obstacles have
  contype 0 and conaffinity 1|2, so the UAV only ever touches obstacles.
  uav_marker_*: a visual-only crosshair (group 1, no contacts, no mass), six
  magenta spokes from 0.07 to 0.22 m along the axes, so the point mass is easy to
  find in a video; the centre stays clear (start/goal markers show through), and it
  changes no physics and no collision answer.
-->
<mujocoinclude>
  <default>
    <default class="uav">
      <joint type="slide" damping="0" armature="0" limited="false"/>
      <motor ctrllimited="true" ctrlrange="-10 10" gear="1"/>
      <default class="uav_collision">
        <geom type="sphere" size="0.05" contype="1" conaffinity="0" group="3" mass="0.5"/>
      </default>
      <default class="uav_visual">
        <geom type="sphere" size="0.05" contype="0" conaffinity="0" group="1" mass="0" material="robot"/>
      </default>
      <default class="uav_marker">
        <geom type="capsule" size="0.012" contype="0" conaffinity="0" group="1" mass="0" rgba="0.95 0.15 0.85 1"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="uav" pos="0 0 0" childclass="uav">
      <joint name="x" axis="1 0 0"/>
      <joint name="y" axis="0 1 0"/>
      <joint name="z" axis="0 0 1"/>
      <geom name="uav_collision" class="uav_collision"/>
      <geom name="uav_visual" class="uav_visual"/>
      <geom name="uav_marker_px" class="uav_marker" fromto="0.07 0 0 0.22 0 0"/>
      <geom name="uav_marker_nx" class="uav_marker" fromto="-0.07 0 0 -0.22 0 0"/>
      <geom name="uav_marker_py" class="uav_marker" fromto="0 0.07 0 0 0.22 0"/>
      <geom name="uav_marker_ny" class="uav_marker" fromto="0 -0.07 0 0 -0.22 0"/>
      <geom name="uav_marker_pz" class="uav_marker" fromto="0 0 0.07 0 0 0.22"/>
      <geom name="uav_marker_nz" class="uav_marker" fromto="0 0 -0.07 0 0 -0.22"/>
      <site name="uav_center" size="0.01" rgba="1 1 1 1" group="4"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="fx" joint="x" class="uav"/>
    <motor name="fy" joint="y" class="uav"/>
    <motor name="fz" joint="z" class="uav"/>
  </actuator>
  <sensor>
    <framepos name="uav_pos" objtype="site" objname="uav_center"/>
    <framelinvel name="uav_vel" objtype="site" objname="uav_center"/>
  </sensor>
</mujocoinclude>
