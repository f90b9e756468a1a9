<!-- Shared look for every mjpath scene: <include>d by each scene.xml. -->
<mujocoinclude>
  <visual>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6" specular="0.1 0.1 0.1"/>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="0"/>
  </visual>
  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.95 0.97 1" width="64" height="64"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.76" width="256" height="256" mark="edge" markrgb="0.6 0.6 0.6"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0"/>
    <material name="obstacle" rgba="0.15 0.15 0.18 1"/>
    <material name="robot" rgba="0.85 0.35 0.1 1"/>
    <material name="link" rgba="0.3 0.45 0.75 1"/>
    <material name="joint" rgba="0.2 0.2 0.25 1"/>
    <material name="goal" rgba="0.1 0.8 0.2 0.6"/>
  </asset>
</mujocoinclude>
