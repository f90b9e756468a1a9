<!--
  3-DOF arm: base yaw, shoulder pitch, elbow pitch (thesis experiment C).

  Geometry (m). The base sits at the world origin; every link points up (+z) at q = 0.
    base column   L0 = 0.20  cylinder r 0.040, turns with the base yaw joint
    upper arm     L1 = 0.30  capsule  r 0.030, mass 1.0 kg
    forearm       L2 = 0.25  capsule  r 0.025, mass 0.6 kg
    base link     mass 1.5 kg
  The end-effector site `ee` is at the forearm tip. Forward kinematics
  (q = base_yaw, shoulder, elbow; both pitch joints turn about the link's y axis,
  so a positive angle tilts the arm towards +x when the yaw is 0):
    r = L1 sin(q1) + L2 sin(q1 + q2)
    ee = (r cos q0, r sin q0, L0 + L1 cos(q1) + L2 cos(q1 + q2))
  Reach: |ee - shoulder| lies in [L1 - L2, L1 + L2] = [0.05, 0.55].

  Joint limits (rad): yaw [-pi, pi], shoulder [-pi/2, pi/2], elbow [-2.5, 2.5];
  the elbow limit keeps the forearm from folding onto the upper arm.

  Actuators: position servos with ctrlrange = joint range (inheritrange) and
  critical damping (dampratio 1, computed by MuJoCo from the reflected inertia at
  qpos0, i.e. the arm pointing straight up). The links have gravcomp 1 and the
  joints actuatorgravcomp, so the gravity compensation is part of the actuation
  (qfrc_actuator), as a controller's gravity feed-forward would be: a position
  command is tracked without a steady-state gravity sag, and at rest the joint
  actuation equals the gravity torque. actuatorfrcrange caps the total joint
  actuation (servo + gravity feed-forward) at 10 / 20 / 10 N m (yaw, shoulder,
  elbow); the shoulder's largest gravity torque (arm horizontal) is about 4 N m.

  Collision bits (obstacles added by sim.arm have contype 0, conaffinity 3):
    base column     contype 1 (bit 1: obstacles only; it stands on the floor)
    upper arm, forearm  contype 3 (bit 1: obstacles, bit 2: the floor)
    floor (scene.xml)   contype 0, conaffinity 2
  Arm geoms have conaffinity 0, so the arm never collides with itself through
  the bit masks. MuJoCo already drops parent-child contacts (base/upper arm,
  upper arm/forearm share a joint and always overlap there); the one
  non-adjacent pair, forearm vs base column, is an explicit <pair> below. With
  the limits above it cannot touch (the elbow limit keeps the tip >= 0.18 m from
  the shoulder); the pair keeps wider limits honest. So every contact that
  involves an arm geom is a collision: with an obstacle, with the floor, or of
  the forearm with the base.
-->
<mujocoinclude>
  <default>
    <default class="arm3">
      <joint type="hinge" armature="0.01" damping="0" limited="true" actuatorgravcomp="true"
             actuatorfrclimited="true" actuatorfrcrange="-10 10"/>
      <position kp="100" dampratio="1" inheritrange="1"/>
      <default class="arm3_collision">
        <geom contype="3" conaffinity="0" group="3" condim="3"/>
        <default class="arm3_base_collision">
          <geom contype="1"/>
        </default>
      </default>
      <default class="arm3_visual">
        <geom contype="0" conaffinity="0" group="1" mass="0" material="link"/>
        <default class="arm3_joint_visual">
          <geom type="cylinder" size="0.04 0.035" material="joint" zaxis="0 1 0"/>
        </default>
      </default>
    </default>
  </default>
  <worldbody>
    <geom name="arm_foot" class="arm3_visual" type="cylinder" size="0.08 0.005" pos="0 0 0.005" material="joint"/>
    <body name="base_link" pos="0 0 0" childclass="arm3" gravcomp="1">
      <inertial pos="0 0 0.1" mass="1.5" diaginertia="0.006 0.006 0.0012"/>
      <joint name="base_yaw" axis="0 0 1" range="-3.14159265 3.14159265"/>
      <geom name="base_collision" class="arm3_base_collision" type="cylinder" fromto="0 0 0 0 0 0.2" size="0.04"/>
      <geom name="base_visual" class="arm3_visual" type="cylinder" fromto="0 0 0 0 0 0.2" size="0.04"/>
      <body name="upper_arm" pos="0 0 0.2" gravcomp="1">
        <inertial pos="0 0 0.15" mass="1.0" diaginertia="0.0077 0.0077 0.00045"/>
        <joint name="shoulder" axis="0 1 0" range="-1.57079633 1.57079633" actuatorfrcrange="-20 20"/>
        <geom name="shoulder_visual" class="arm3_joint_visual"/>
        <geom name="upper_arm_collision" class="arm3_collision" type="capsule" fromto="0 0 0 0 0 0.3" size="0.03"/>
        <geom name="upper_arm_visual" class="arm3_visual" type="capsule" fromto="0 0 0 0 0 0.3" size="0.03"/>
        <body name="forearm" pos="0 0 0.3" gravcomp="1">
          <inertial pos="0 0 0.125" mass="0.6" diaginertia="0.0032 0.0032 0.0002"/>
          <joint name="elbow" axis="0 1 0" range="-2.5 2.5"/>
          <geom name="elbow_visual" class="arm3_joint_visual" size="0.032 0.03"/>
          <geom name="forearm_collision" class="arm3_collision" type="capsule" fromto="0 0 0 0 0 0.25" size="0.025"/>
          <geom name="forearm_visual" class="arm3_visual" type="capsule" fromto="0 0 0 0 0 0.25" size="0.025"/>
          <site name="ee" pos="0 0 0.25" size="0.012" rgba="0.1 0.8 0.2 1" group="2"/>
        </body>
      </body>
    </body>
  </worldbody>
  <contact>
    <pair name="forearm_base" geom1="forearm_collision" geom2="base_collision"/>
  </contact>
  <actuator>
    <position name="base_yaw" joint="base_yaw" class="arm3"/>
    <position name="shoulder" joint="shoulder" class="arm3"/>
    <position name="elbow" joint="elbow" class="arm3"/>
  </actuator>
  <sensor>
    <framepos name="ee_pos" objtype="site" objname="ee"/>
  </sensor>
</mujocoinclude>
