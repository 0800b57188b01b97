<!-- The moving land platform: a mocap body whose origin is point T (Fig. 2), the deck's centre,
     at z_0 = 2 m above the ground. quadsim moves it every control step (position and yaw). -->
<mujoco model="platform">
  <asset>
    <material name="deck" rgba="0.1 0.6 0.25 1"/>
    <material name="chassis" rgba="0.25 0.25 0.3 1"/>
    <material name="mark" rgba="1 1 1 1"/>
  </asset>
  <worldbody>
    <body name="platform" mocap="true" pos="50 50 2">
      <geom name="deck" type="box" size="1.5 0.9 0.04" pos="0 0 -0.04" material="deck"
            contype="0" conaffinity="0" group="1"/>
      <geom name="pad" type="cylinder" size="0.45 0.005" pos="0 0 0.002" material="mark"
            contype="0" conaffinity="0" group="1"/>
      <geom name="chassis" type="box" size="1.6 0.8 0.75" pos="0 0 -0.95" material="chassis"
            contype="0" conaffinity="0" group="1"/>
      <geom name="cab" type="box" size="0.4 0.8 0.3" pos="1.3 0 0.2" material="chassis"
            contype="0" conaffinity="0" group="1"/>
      <site name="target" pos="0 0 0" size="0.05"/>
    </body>
  </worldbody>
</mujoco>
