<!-- quadsim quadrotor: the vehicle of "Guidance and Control of a Quadrotor towards a Moving Land
     Platform", Table 1. Every number and frame is explained in models/README.md. quadsim.model
     rebuilds this model from quadsim/params.py through MjSpec; these numbers are its defaults. -->
<mujoco model="quadrotor">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="quad">
      <geom contype="0" conaffinity="0" group="2" density="0"/>
      <site group="4"/>
      <default class="rotor">
        <!-- Rotors spin freely about body z; quadsim.engine sets their speed every control step. -->
        <joint type="hinge" axis="0 0 1" damping="0" armature="0" limited="false"/>
        <geom type="cylinder" size="0.11 0.004" pos="0 0 0.02" rgba="0.2 0.2 0.2 0.35"/>
      </default>
      <default class="blade">
        <geom type="box" size="0.11 0.012 0.003" pos="0 0 0.024"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="hub" rgba="0.85 0.15 0.1 1"/>
    <material name="arm" rgba="0.15 0.15 0.15 1"/>
    <material name="blade_ccw" rgba="0.1 0.5 0.9 1"/>
    <material name="blade_cw" rgba="0.95 0.75 0.1 1"/>
  </asset>

  <worldbody>
    <body name="quadrotor" pos="0 0 0" childclass="quad">
      <freejoint name="root"/>
      <!-- Hub: m - 4 m_r, and J minus the rotors' share so that the whole vehicle has J (README). -->
      <inertial pos="0 0 0" mass="1.8" diaginertia="0.19135 0.19135 0.2875"/>
      <geom name="hub" type="box" size="0.08 0.08 0.03" material="hub"/>
      <geom name="arm_x" type="box" size="0.25 0.012 0.01" material="arm"/>
      <geom name="arm_y" type="box" size="0.012 0.25 0.01" material="arm"/>
      <geom name="nose" type="sphere" size="0.025" pos="0.1 0 0.02" rgba="1 1 1 1"/>
      <site name="imu" pos="0 0 0"/>
      <!-- Thrust sites, one per rotor: rotor 1 on -x, 2 on +y, 3 on +x, 4 on -y (Eqs. 14-15, z up). -->
      <site name="thrust1" pos="-0.25 0 0"/>
      <site name="thrust2" pos="0 0.25 0"/>
      <site name="thrust3" pos="0.25 0 0"/>
      <site name="thrust4" pos="0 -0.25 0"/>
      <body name="rotor1" pos="-0.25 0 0" childclass="rotor">
        <joint name="rotor1"/>
        <inertial pos="0 0 0" mass="0.05" diaginertia="6e-4 6e-4 1e-3"/>
        <geom name="disc1"/>
        <geom name="blade1" class="blade" material="blade_ccw"/>
      </body>
      <body name="rotor2" pos="0 0.25 0" childclass="rotor">
        <joint name="rotor2"/>
        <inertial pos="0 0 0" mass="0.05" diaginertia="6e-4 6e-4 1e-3"/>
        <geom name="disc2"/>
        <geom name="blade2" class="blade" material="blade_cw"/>
      </body>
      <body name="rotor3" pos="0.25 0 0" childclass="rotor">
        <joint name="rotor3"/>
        <inertial pos="0 0 0" mass="0.05" diaginertia="6e-4 6e-4 1e-3"/>
        <geom name="disc3"/>
        <geom name="blade3" class="blade" material="blade_ccw"/>
      </body>
      <body name="rotor4" pos="0 -0.25 0" childclass="rotor">
        <joint name="rotor4"/>
        <inertial pos="0 0 0" mass="0.05" diaginertia="6e-4 6e-4 1e-3"/>
        <geom name="disc4"/>
        <geom name="blade4" class="blade" material="blade_cw"/>
      </body>
    </body>
  </worldbody>

  <!-- ctrl = thrust F_j = b Omega_j^2 in N along body z; gear[5] = +-d/b adds the reaction torque
       d Omega_j^2 about body z with the signs of Eq. 16 (-,+,-,+). "ideal" mode: ctrl unlimited
       (signed thrust); "physical" mode: ctrlrange [0, b Omega_max^2], set by quadsim.model. -->
  <actuator>
    <motor name="rotor1" site="thrust1" gear="0 0 1 0 0 -0.02" ctrllimited="false"/>
    <motor name="rotor2" site="thrust2" gear="0 0 1 0 0 0.02" ctrllimited="false"/>
    <motor name="rotor3" site="thrust3" gear="0 0 1 0 0 -0.02" ctrllimited="false"/>
    <motor name="rotor4" site="thrust4" gear="0 0 1 0 0 0.02" ctrllimited="false"/>
  </actuator>
</mujoco>
