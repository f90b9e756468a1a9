<!--
  Cart-pole (thesis experiment A): a cart on a rail along x carrying a pole on a
  free hinge (no damping, no limit).

    cart   1.0 kg, box 0.3 x 0.2 x 0.1 m, slide joint `slider` along x,
           range [-5, 5] m: a hard stop just outside the task's |x| < 4.8 m
    pole   0.1 kg, 1.0 m long uniform capsule (r 0.02 m), hinge `hinge` about y
           at the cart's centre; theta = 0 is upright, theta > 0 tilts to +x
  These are the classic cart-pole numbers (Barto, Sutton & Anderson 1983:
  cart 1 kg, pole 0.1 kg, pole length 1 m).

  The cart is driven by a velocity servo `drive` (force = kv (u - v), kv = 10
  N s/m, ctrlrange +-1 m/s). The two discrete actions of the task are
  u = -1 and u = +1 m/s. From rest a command pushes with kv * 1 m/s = 10 N, the
  classic cart-pole's bang-bang force, and the servo's time constant
  (m_cart + m_pole) / kv = 0.11 s is several 20 ms control steps long, so
  alternating actions act like a force pulse of adjustable sign rather than a
  jump in velocity; that is what makes balancing with two actions possible
  (tests/test_models.py balances it with a bang-bang rule). The force is capped
  at +-20 N (forcerange).

  No contacts: every geom has contype = conaffinity = 0; the mass sits in the
  `cartpole_body` geoms (group 3), the visual geoms are massless (group 1).
-->
<mujocoinclude>
  <default>
    <default class="cartpole">
      <joint damping="0" armature="0"/>
      <velocity kv="10" ctrlrange="-1 1" forcerange="-20 20"/>
      <default class="cartpole_body">
        <geom contype="0" conaffinity="0" group="3"/>
      </default>
      <default class="cartpole_visual">
        <geom contype="0" conaffinity="0" group="1" mass="0"/>
      </default>
    </default>
  </default>
  <worldbody>
    <geom name="rail" class="cartpole_visual" type="capsule" fromto="-5.2 0 1 5.2 0 1" size="0.015" material="joint"/>
    <geom name="stop_left" class="cartpole_visual" type="box" pos="-5.2 0 1" size="0.02 0.06 0.06" material="obstacle"/>
    <geom name="stop_right" class="cartpole_visual" type="box" pos="5.2 0 1" size="0.02 0.06 0.06" material="obstacle"/>
    <body name="cart" pos="0 0 1" childclass="cartpole">
      <joint name="slider" type="slide" axis="1 0 0" range="-5 5"/>
      <geom name="cart_body" class="cartpole_body" type="box" size="0.15 0.1 0.05" mass="1.0"/>
      <geom name="cart_visual" class="cartpole_visual" type="box" size="0.15 0.1 0.05" material="robot"/>
      <body name="pole" pos="0 0 0">
        <joint name="hinge" type="hinge" axis="0 1 0"/>
        <geom name="pole_body" class="cartpole_body" type="capsule" fromto="0 0 0 0 0 1" size="0.02" mass="0.1"/>
        <geom name="pole_visual" class="cartpole_visual" type="capsule" fromto="0 0 0 0 0 1" size="0.02" material="link"/>
        <site name="pole_tip" pos="0 0 1" size="0.02" group="4"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="drive" joint="slider" class="cartpole"/>
  </actuator>
  <sensor>
    <jointpos name="cart_x" joint="slider"/>
    <jointvel name="cart_v" joint="slider"/>
    <jointpos name="pole_theta" joint="hinge"/>
    <jointvel name="pole_omega" joint="hinge"/>
  </sensor>
</mujocoinclude>
