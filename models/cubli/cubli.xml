<!--
  Cubli with one momentum wheel (thesis experiment B), at the scale of the ETH
  Cubli (Gajamohan et al., IROS 2012: a 15 cm cube). The cube is a free body on
  the floor; the wheel spins about the cube's x axis, so the cube rolls from
  face to face along y.

    frame  m_f = 1.0 kg, edge e = 0.15 m, inertia of a uniform cube
           I_f = m_f e^2 / 6 = 3.75e-3 kg m^2 about every axis through its centre
    wheel  m_w = 0.3 kg disk, r = 0.06 m, 0.012 m thick, at the cube's centre
           I_w = m_w r^2 / 2 = 5.4e-4 kg m^2 about x
           (transverse m_w (3 r^2 + h^2) / 12 = 2.736e-4 kg m^2)
    total  m = 1.3 kg, centre of mass at the cube's centre

  Actuators on the hinge `wheel`:
    `wheel_speed`  velocity servo, torque kv (u - omega) with kv = 0.01 N m s/rad,
                   ctrlrange +-omega_max = +-350 rad/s (3340 rpm), torque capped at
                   +-0.2 N m; the reaction on the frame stays well below the
                   m g e / 2 = 0.956 N m that would tip the cube, so spinning up
                   never tips it; 0 -> 350 rad/s takes about 1 s.
    `brake`        damper, torque -kv u omega with kv = 0.1 N m s/rad, u in [0, 1]
                   (1 = brake on): the wheel locks to the frame within ~5 ms.
                   Set `wheel_speed` to 0 while braking, or the servo fights it.

  Why braking at top speed tips the cube onto its next face. The wheel's angular
  momentum about the contact edge (it spins about its own centre, which is at
  rest) is I_w omega. Braking is short, so that momentum is kept about the edge
  and the locked cube + wheel turn about the edge with
    Omega = I_w omega / I_edge,  kinetic energy (I_w omega)^2 / (2 I_edge),
  where I_edge = I_f + I_w + m (e / sqrt 2)^2
               = 3.75e-3 + 5.4e-4 + 1.3 * 0.01125 = 1.8915e-2 kg m^2.
  To go over the edge the centre of mass must rise from e/2 to e/sqrt(2):
    E_lift = m g (sqrt 2 - 1) e / 2 = 1.3 * 9.81 * 0.41421 * 0.075 = 0.3962 J.
  So the wheel needs omega >= sqrt(2 I_edge E_lift) / I_w = 0.12243 / 5.4e-4
  = 226.7 rad/s. At omega_max = 350 rad/s the wheel carries I_w omega =
  0.189 N m s, giving 0.944 J = 2.38 E_lift: margin for the momentum that gravity
  takes away while the brake acts and for the contact. The impact on the next
  edge keeps only about (I_cm / I_edge)^2 = 1/20 of the energy (angular momentum
  about the new edge is conserved), far below E_lift, so the cube stops on the
  next face instead of rolling on. Braking at -omega tips it towards +y, at +omega
  towards -y. tests/test_models.py checks these numbers against the compiled
  model and by simulation.

  Contact: the frame's box collides with the floor (friction 1.5: a pivot about
  the edge needs a friction impulse about as large as the normal one). The wheel
  is inside the frame and has no collision geom.
-->
<mujocoinclude>
  <default>
    <default class="cubli">
      <joint damping="0" armature="0"/>
      <default class="cubli_collision">
        <geom type="box" size="0.075 0.075 0.075" contype="1" conaffinity="1" group="3" mass="0" friction="1.5 0.005 0.0001" condim="3" solref="0.005 1"/>
      </default>
      <default class="cubli_visual">
        <geom contype="0" conaffinity="0" group="1" mass="0"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="cube" pos="0 0 0.075" childclass="cubli">
      <freejoint name="cube_free"/>
      <inertial pos="0 0 0" mass="1.0" diaginertia="3.75e-3 3.75e-3 3.75e-3"/>
      <geom name="cube_collision" class="cubli_collision"/>
      <geom name="cube_visual" class="cubli_visual" type="box" size="0.075 0.075 0.075" rgba="0.12 0.12 0.14 0.35"/>
      <site name="cube_center" size="0.01" group="4"/>
      <body name="wheel" pos="0 0 0">
        <inertial pos="0 0 0" mass="0.3" diaginertia="5.4e-4 2.736e-4 2.736e-4"/>
        <joint name="wheel" type="hinge" axis="1 0 0"/>
        <geom name="wheel_visual" class="cubli_visual" type="cylinder" size="0.06 0.006" zaxis="1 0 0" material="robot"/>
        <geom name="wheel_mark" class="cubli_visual" type="box" size="0.007 0.05 0.005" pos="0.0 0.02 0" material="joint"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="wheel_speed" joint="wheel" kv="0.01" ctrlrange="-350 350" forcerange="-0.2 0.2"/>
    <damper name="brake" joint="wheel" kv="0.1" ctrlrange="0 1"/>
  </actuator>
  <sensor>
    <jointvel name="wheel_omega" joint="wheel"/>
    <framepos name="cube_pos" objtype="site" objname="cube_center"/>
    <framelinvel name="cube_vel" objtype="site" objname="cube_center"/>
    <framequat name="cube_quat" objtype="site" objname="cube_center"/>
  </sensor>
</mujocoinclude>
