<!-- quadsim scene: the quadrotor, the moving land platform (mocap body "platform"), a visual floor,
     lights and cameras. Nothing collides: the paper's engagement has no ground contact. -->
<mujoco model="quadsim scene">
  <include file="quadrotor.xml"/>
  <include file="platform.xml"/>

  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag autoreset="disable" contact="disable"/>
  </option>

  <visual>
    <global offwidth="1920" offheight="1080" azimuth="-120" elevation="-25"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.6 0.6 0.6" specular="0.1 0.1 0.1"/>
    <map znear="0.0007" zfar="42"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.95 0.97 1"
             width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.78 0.8 0.74" rgb2="0.7 0.73 0.66"
             width="512" height="512" mark="edge" markrgb="0.6 0.62 0.56"/>
    <material name="ground" texture="grid" texrepeat="40 40" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 50" dir="-0.3 -0.2 -1" castshadow="false"/>
    <geom name="floor" type="plane" size="200 200 50" pos="40 0 0" material="ground"
          contype="0" conaffinity="0"/>
    <camera name="chase" mode="trackcom" target="quadrotor" pos="-6 -6 4" xyaxes="1 -1 0 0.35 0.35 1"/>
    <camera name="side" pos="35 -90 25" xyaxes="1 0 0 0 0.3 1"/>
    <camera name="top" pos="40 0 160" xyaxes="1 0 0 0 1 0"/>
  </worldbody>

  <!-- Hover at z = 2 m: ctrl = m g / 4 = 4.905 N per rotor; rotors at Omega_h = 313.209 rad/s with
       the "coherent" spin directions (1, -1, 1, -1) (models/README.md). -->
  <keyframe>
    <key name="hover" qpos="0 0 2 1 0 0 0 0 0 0 0"
         qvel="0 0 0 0 0 0 313.2091952673165 -313.2091952673165 313.2091952673165 -313.2091952673165"
         ctrl="4.905 4.905 4.905 4.905" mpos="50 50 2" mquat="1 0 0 0"/>
  </keyframe>
</mujoco>
