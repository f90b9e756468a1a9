<!--
  Crazyflie 2.x class X quadrotor, written for mjpath from published figures:

    mass m            0.027 kg                       gym-pybullet-drones cf2x.urdf (Panerati et al.,
    inertia J         diag(1.4e-5, 1.4e-5, 2.17e-5)    IROS 2021), from Foerster, "System
                      kg m^2                           identification of the Crazyflie 2.0 nano
    arm length L      0.0397 m (centre to rotor)       quadrocopter", ETH Zurich 2015
    prop radius       0.0231 m                       cf2x.urdf prop_radius 2.31348e-2
    kf                3.16e-10 N/rpm^2               cf2x.urdf kf (Foerster 2015)
    km                7.94e-12 N m/rpm^2             cf2x.urdf km (Foerster 2015)
    thrust/weight     2.25                           cf2x.urdf thrust2weight

  Each rotor is a motor on a site whose control is that rotor's thrust T (N), so
  ctrl = kf w^2 and the reaction torque is km w^2 = (km / kf) T = 0.025127 T (N m):
  gear = "0 0 1 0 0 +-0.025127". Max thrust per rotor = 2.25 m g / 4 = 0.148982 N
  (21 713 rpm); hover = m g / 4 = 0.0662175 N.

  Rotors, numbered as the Crazyflie's M1..M4 (clockwise seen from above, x forward):
    rotor1 front-right (+x, -y)  spins CCW -> reaction torque -z (gear -0.025127)
    rotor2 back-right  (-x, -y)  spins CW  -> reaction torque +z (gear +0.025127)
    rotor3 back-left   (-x, +y)  spins CCW -> -z
    rotor4 front-left  (+x, +y)  spins CW  -> +z
  so the rotors on each diagonal spin the same way and their reaction torques
  cancel at equal thrust (tests/test_quadrotor.py checks both).

  Collision: one sphere of radius 0.065 m centred on the body. The prop tips reach
  L + 0.0231 = 0.0628 m from the centre, so the sphere covers the whole vehicle,
  props included, with 2 mm to spare. Scenes flown by the quadrotor should use
  robot_radius = 0.065 (sim.quadrotor.QUADROTOR_RADIUS reads it from this file).
  Collision bits as the point mass: contype 1, conaffinity 0 (only obstacles touch it).
  The optional first-order motor lag is added at compile time (sim.quadrotor).
-->
<mujocoinclude>
  <default>
    <default class="quadrotor">
      <site type="sphere" size="0.003" group="4" rgba="1 1 1 1"/>
      <motor ctrllimited="true" ctrlrange="0 0.148982"/>
      <default class="quad_collision">
        <geom type="sphere" size="0.065" contype="1" conaffinity="0" group="3" mass="0" rgba="1 1 1 0.15"/>
      </default>
      <default class="quad_visual">
        <geom contype="0" conaffinity="0" group="1" mass="0" material="robot"/>
        <default class="quad_arm">
          <geom type="capsule" size="0.0035" material="link"/>
        </default>
        <default class="quad_motor">
          <geom type="cylinder" size="0.0045 0.006" material="joint"/>
        </default>
        <default class="quad_prop_ccw">
          <geom type="cylinder" size="0.0231 0.0007" rgba="0.95 0.55 0.1 0.55"/>
        </default>
        <default class="quad_prop_cw">
          <geom type="cylinder" size="0.0231 0.0007" rgba="0.1 0.6 0.95 0.55"/>
        </default>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="quadrotor" pos="0 0 0" childclass="quadrotor">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="0.027" diaginertia="1.4e-5 1.4e-5 2.17e-5"/>
      <geom name="quad_collision" class="quad_collision"/>
      <geom name="hub" class="quad_visual" type="box" size="0.016 0.012 0.004"/>
      <geom name="nose" class="quad_visual" type="box" size="0.004 0.004 0.003" pos="0.018 0 0.002" rgba="0.9 0.1 0.1 1"/>
      <geom name="arm1" class="quad_arm" fromto="0 0 0 0.028072 -0.028072 0"/>
      <geom name="arm2" class="quad_arm" fromto="0 0 0 -0.028072 -0.028072 0"/>
      <geom name="arm3" class="quad_arm" fromto="0 0 0 -0.028072 0.028072 0"/>
      <geom name="arm4" class="quad_arm" fromto="0 0 0 0.028072 0.028072 0"/>
      <geom name="motor1" class="quad_motor" pos="0.028072 -0.028072 0"/>
      <geom name="motor2" class="quad_motor" pos="-0.028072 -0.028072 0"/>
      <geom name="motor3" class="quad_motor" pos="-0.028072 0.028072 0"/>
      <geom name="motor4" class="quad_motor" pos="0.028072 0.028072 0"/>
      <geom name="prop1" class="quad_prop_ccw" pos="0.028072 -0.028072 0.0067"/>
      <geom name="prop2" class="quad_prop_cw" pos="-0.028072 -0.028072 0.0067"/>
      <geom name="prop3" class="quad_prop_ccw" pos="-0.028072 0.028072 0.0067"/>
      <geom name="prop4" class="quad_prop_cw" pos="0.028072 0.028072 0.0067"/>
      <site name="quad_center" pos="0 0 0"/>
      <site name="rotor1" pos="0.028072 -0.028072 0.0067"/>
      <site name="rotor2" pos="-0.028072 -0.028072 0.0067"/>
      <site name="rotor3" pos="-0.028072 0.028072 0.0067"/>
      <site name="rotor4" pos="0.028072 0.028072 0.0067"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="thrust1" site="rotor1" gear="0 0 1 0 0 -0.025127" class="quadrotor"/>
    <motor name="thrust2" site="rotor2" gear="0 0 1 0 0 0.025127" class="quadrotor"/>
    <motor name="thrust3" site="rotor3" gear="0 0 1 0 0 -0.025127" class="quadrotor"/>
    <motor name="thrust4" site="rotor4" gear="0 0 1 0 0 0.025127" class="quadrotor"/>
  </actuator>
  <sensor>
    <framepos name="quad_pos" objtype="site" objname="quad_center"/>
    <framelinvel name="quad_vel" objtype="site" objname="quad_center"/>
    <gyro name="quad_gyro" site="quad_center"/>
  </sensor>
</mujocoinclude>
