<mujoco model="car">
  <compiler angle="radian"/>

  <asset>
    <mesh name="body0_e6e830eb" vertex="-1.8 0.915 0.419281 -2.1542 0.915 0.391 -2.245 0.915 0.217 -2.245 0.915 -0.363 -1.8 0.915 -0.363 -1.8 -0.915 0.419281 -2.1542 -0.915 0.391 -2.245 -0.915 0.217 -2.245 -0.915 -0.363 -1.8 -0.915 -0.363" face="2 1 0 3 2 0 4 3 0 6 7 5 7 8 5 8 9 5 6 5 0 1 6 0 7 6 1 2 7 1 8 7 2 3 8 2 9 8 3 4 9 3 5 9 4 0 5 4"/>
    <mesh name="body1_0d8f1d8a" vertex="-1 0.915 0.460224 -1.2462 0.915 0.4635 -1.8 0.915 0.419281 -1.8 0.915 0.16 -1 0.915 0.16 -1 -0.915 0.460224 -1.2462 -0.915 0.4635 -1.8 -0.915 0.419281 -1.8 -0.915 0.16 -1 -0.915 0.16" face="2 1 0 3 2 0 4 3 0 6 7 5 7 8 5 8 9 5 6 5 0 1 6 0 7 6 1 2 7 1 8 7 2 3 8 2 9 8 3 4 9 3 5 9 4 0 5 4"/>
    <mesh name="body2_2e3ec55d" vertex="1.05 0.915 0.425158 0.933 0.915 0.4345 -1 0.915 0.460224 -1 0.915 -0.363 1.05 0.915 -0.363 1.05 -0.915 0.425158 0.933 -0.915 0.4345 -1 -0.915 0.460224 -1 -0.915 -0.363 1.05 -0.915 -0.363" face="2 1 0 3 2 0 4 3 0 6 7 5 7 8 5 8 9 5 6 5 0 1 6 0 7 6 1 2 7 1 8 7 2 3 8 2 9 8 3 4 9 3 5 9 4 0 5 4"/>
    <mesh name="body3_2776094b" vertex="1.85 0.915 0.361281 1.05 0.915 0.425158 1.05 0.915 0.16 1.85 0.915 0.16 1.85 -0.915 0.361281 1.05 -0.915 0.425158 1.05 -0.915 0.16 1.85 -0.915 0.16" face="2 1 0 3 2 0 5 6 4 6 7 4 5 4 0 1 5 0 6 5 1 2 6 1 7 6 2 3 7 2 4 7 3 0 4 3"/>
    <mesh name="body4_ff373da3" vertex="2.295 0.915 -0.363 2.295 0.915 0.188 2.2042 0.915 0.333 1.85 0.915 0.361281 1.85 0.915 -0.363 2.295 -0.915 -0.363 2.295 -0.915 0.188 2.2042 -0.915 0.333 1.85 -0.915 0.361281 1.85 -0.915 -0.363" face="2 1 0 3 2 0 4 3 0 6 7 5 7 8 5 8 9 5 6 5 0 1 6 0 7 6 1 2 7 1 8 7 2 3 8 2 9 8 3 4 9 3 5 9 4 0 5 4"/>
    <mesh name="greenhouse_d13c1200" vertex="1.0238 0.78366 0.391 0.1158 0.727975 1.0145 -0.1112 0.723442 1.06525 -0.8376 0.723442 1.06525 -1.0192 0.727975 1.0145 -1.5186 0.78107 0.42 1.0238 -0.78366 0.391 0.1158 -0.727975 1.0145 -0.1112 -0.723442 1.06525 -0.8376 -0.723442 1.06525 -1.0192 -0.727975 1.0145 -1.5186 -0.78107 0.42" face="2 1 0 3 2 0 4 3 0 5 4 0 7 8 6 8 9 6 9 10 6 10 11 6 7 6 0 1 7 0 8 7 1 2 8 1 9 8 2 3 9 2 10 9 3 4 10 3 11 10 4 5 11 4 6 11 5 0 6 5"/>
  </asset>

  <worldbody>
    <geom name="floor" size="200 200 1" type="plane" conaffinity="5" rgba="0.35 0.35 0.35 1"/>
    <light pos="0 0 20"/>
    <body name="car" pos="0 0 0.55">
      <inertial pos="0 0 0" mass="1300" diaginertia="600 2500 2900"/>
      <joint name="car/free" type="free"/>
      <geom name="car/collision" size="2.3 0.925 0.725" pos="0.025 0 0.362" type="box" contype="2" conaffinity="2" rgba="1 0 0 0" mass="0"/>
      <geom name="car/body0" pos="7.10543e-15 0 -4.33681e-17" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.06 0.06 0.07 1" mass="0" mesh="body0_e6e830eb"/>
      <geom name="car/body1" pos="6.88338e-15 0 -1.4988e-15" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.06 0.06 0.07 1" mass="0" mesh="body1_0d8f1d8a"/>
      <geom name="car/body2" pos="-1.52656e-16 0 -3.33067e-16" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.06 0.06 0.07 1" mass="0" mesh="body2_2e3ec55d"/>
      <geom name="car/body3" pos="-8.21565e-15 0 -1.60982e-15" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.06 0.06 0.07 1" mass="0" mesh="body3_2776094b"/>
      <geom name="car/body4" pos="-5.32907e-15 0 4.16334e-17" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.06 0.06 0.07 1" mass="0" mesh="body4_ff373da3"/>
      <geom name="car/greenhouse" pos="2.9976e-15 0 -6.10623e-15" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.08 0.1 0.13 1" mass="0" mesh="greenhouse_d13c1200"/>
      <geom name="car/roof" size="0.4313 0.7265 0.018125" pos="-0.4517 0 1.06887" type="box" contype="0" conaffinity="0" group="1" rgba="0.06 0.06 0.07 1" mass="0"/>
      <geom name="car/pillar0" size="0.04 0.856 0.315375" pos="-0.2928 0 0.749875" type="box" contype="0" conaffinity="0" group="1" rgba="0.06 0.06 0.07 1" mass="0"/>
      <geom name="car/bumper_front" size="0.06 0.89725 0.10875" pos="2.265 0 -0.18175" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
      <geom name="car/bumper_rear" size="0.06 0.89725 0.10875" pos="-2.215 0 -0.18175" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
      <geom name="car/lamp_head_left" size="0.02 0.1295 0.045" pos="2.305 0.592 0.291" type="box" contype="0" conaffinity="0" group="1" rgba="0.85 0.85 0.8 1" mass="0"/>
      <geom name="car/lamp_head_right" size="0.02 0.1295 0.045" pos="2.305 -0.592 0.291" type="box" contype="0" conaffinity="0" group="1" rgba="0.85 0.85 0.8 1" mass="0"/>
      <geom name="car/lamp_signal_front_left" size="0.02 0.078625 0.045" pos="2.305 0.818625 0.291" type="box" contype="0" conaffinity="0" group="1" rgba="0.45 0.28 0.05 1" mass="0"/>
      <geom name="car/lamp_signal_front_right" size="0.02 0.078625 0.045" pos="2.305 -0.818625 0.291" type="box" contype="0" conaffinity="0" group="1" rgba="0.45 0.28 0.05 1" mass="0"/>
      <geom name="car/lamp_brake_left" size="0.02 0.1295 0.045" pos="-2.255 0.592 0.291" type="box" contype="0" conaffinity="0" group="1" rgba="0.35 0.02 0.02 1" mass="0"/>
      <geom name="car/lamp_brake_right" size="0.02 0.1295 0.045" pos="-2.255 -0.592 0.291" type="box" contype="0" conaffinity="0" group="1" rgba="0.35 0.02 0.02 1" mass="0"/>
      <geom name="car/lamp_signal_rear_left" size="0.02 0.078625 0.045" pos="-2.255 0.818625 0.291" type="box" contype="0" conaffinity="0" group="1" rgba="0.45 0.28 0.05 1" mass="0"/>
      <geom name="car/lamp_signal_rear_right" size="0.02 0.078625 0.045" pos="-2.255 -0.818625 0.291" type="box" contype="0" conaffinity="0" group="1" rgba="0.45 0.28 0.05 1" mass="0"/>
      <site name="car/dash_mount" size="0.03" pos="0.5698 0 0.70275" group="3"/>
      <body name="car/upright_fl" pos="1.475 0.79 -0.21">
        <inertial pos="0 0 0" mass="20" diaginertia="0.5 0.5 0.5"/>
        <joint name="car/suspension_fl" type="slide" stiffness="25000" range="-0.175052 0.124948" springref="-0.124948" damping="3500" limited="true"/>
        <joint name="car/steer_fl" range="-0.61 0.61" damping="241.998" limited="true"/>
        <body name="car/wheel_fl" pos="-0.025 0 0">
          <inertial pos="0 0 0" mass="30" diaginertia="1.445 2.89 1.445"/>
          <joint name="car/spin_fl" damping="0.05" frictionloss="14.746" axis="0 1 0"/>
          <geom name="car/tyre_fl" size="0.34 0.1225 0.34" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="1.02 0.01 0" solref="0.0390681" rgba="0 0 0 0" mass="0"/>
          <geom name="car/wheel_fl" size="0.34 0.1225" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.04 0.04 0.04 1" mass="0"/>
          <geom name="car/wheel_fl/hub" size="0.2108 0.1265" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.62 0.63 0.66 1" mass="0"/>
          <geom name="car/wheel_fl/spoke0" size="0.204 0.1305 0.0204" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
          <geom name="car/wheel_fl/spoke1" size="0.204 0.1305 0.0204" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
        </body>
      </body>
      <body name="car/upright_fr" pos="1.475 -0.79 -0.21">
        <inertial pos="0 0 0" mass="20" diaginertia="0.5 0.5 0.5"/>
        <joint name="car/suspension_fr" type="slide" stiffness="25000" range="-0.175052 0.124948" springref="-0.124948" damping="3500" limited="true"/>
        <joint name="car/steer_fr" range="-0.61 0.61" damping="241.998" limited="true"/>
        <body name="car/wheel_fr" pos="-0.025 0 0">
          <inertial pos="0 0 0" mass="30" diaginertia="1.445 2.89 1.445"/>
          <joint name="car/spin_fr" damping="0.05" frictionloss="14.746" axis="0 1 0"/>
          <geom name="car/tyre_fr" size="0.34 0.1225 0.34" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="1.02 0.01 0" solref="0.0390681" rgba="0 0 0 0" mass="0"/>
          <geom name="car/wheel_fr" size="0.34 0.1225" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.04 0.04 0.04 1" mass="0"/>
          <geom name="car/wheel_fr/hub" size="0.2108 0.1265" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.62 0.63 0.66 1" mass="0"/>
          <geom name="car/wheel_fr/spoke0" size="0.204 0.1305 0.0204" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
          <geom name="car/wheel_fr/spoke1" size="0.204 0.1305 0.0204" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
        </body>
      </body>
      <body name="car/upright_rl" pos="-1.4 0.79 -0.21">
        <inertial pos="0 0 0" mass="20" diaginertia="0.5 0.5 0.5"/>
        <joint name="car/suspension_rl" type="slide" stiffness="25000" range="-0.169888 0.130112" springref="-0.130112" damping="3500" limited="true"/>
        <body name="car/wheel_rl">
          <inertial pos="0 0 0" mass="30" diaginertia="1.445 2.89 1.445"/>
          <joint name="car/spin_rl" damping="0.05" frictionloss="15.2726" axis="0 1 0"/>
          <geom name="car/tyre_rl" size="0.34 0.1225 0.34" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="1.02 0.01 0" solref="0.0390681" rgba="0 0 0 0" mass="0"/>
          <geom name="car/wheel_rl" size="0.34 0.1225" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.04 0.04 0.04 1" mass="0"/>
          <geom name="car/wheel_rl/hub" size="0.2108 0.1265" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.62 0.63 0.66 1" mass="0"/>
          <geom name="car/wheel_rl/spoke0" size="0.204 0.1305 0.0204" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
          <geom name="car/wheel_rl/spoke1" size="0.204 0.1305 0.0204" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
        </body>
      </body>
      <body name="car/upright_rr" pos="-1.4 -0.79 -0.21">
        <inertial pos="0 0 0" mass="20" diaginertia="0.5 0.5 0.5"/>
        <joint name="car/suspension_rr" type="slide" stiffness="25000" range="-0.169888 0.130112" springref="-0.130112" damping="3500" limited="true"/>
        <body name="car/wheel_rr">
          <inertial pos="0 0 0" mass="30" diaginertia="1.445 2.89 1.445"/>
          <joint name="car/spin_rr" damping="0.05" frictionloss="15.2726" axis="0 1 0"/>
          <geom name="car/tyre_rr" size="0.34 0.1225 0.34" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="1.02 0.01 0" solref="0.0390681" rgba="0 0 0 0" mass="0"/>
          <geom name="car/wheel_rr" size="0.34 0.1225" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.04 0.04 0.04 1" mass="0"/>
          <geom name="car/wheel_rr/hub" size="0.2108 0.1265" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.62 0.63 0.66 1" mass="0"/>
          <geom name="car/wheel_rr/spoke0" size="0.204 0.1305 0.0204" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
          <geom name="car/wheel_rr/spoke1" size="0.204 0.1305 0.0204" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <fixed name="car/anti_roll_front" stiffness="16023.1" springlength="0">
      <joint joint="car/suspension_fl" coef="1"/>
      <joint joint="car/suspension_fr" coef="-1"/>
    </fixed>
    <fixed name="car/anti_roll_rear" stiffness="6409.23" springlength="0">
      <joint joint="car/suspension_rl" coef="1"/>
      <joint joint="car/suspension_rr" coef="-1"/>
    </fixed>
    <fixed name="car/drive" springlength="0">
      <joint joint="car/spin_rl" coef="0.5"/>
      <joint joint="car/spin_rr" coef="0.5"/>
    </fixed>
    <fixed name="car/brakes" springlength="0">
      <joint joint="car/spin_fl" coef="1"/>
      <joint joint="car/spin_fr" coef="1"/>
      <joint joint="car/spin_rl" coef="0.6"/>
      <joint joint="car/spin_rr" coef="0.6"/>
    </fixed>
  </tendon>

  <equality>
    <joint name="car/steering_link" joint1="car/steer_fr" joint2="car/steer_fl"/>
  </equality>

  <actuator>
    <general name="car/throttle" tendon="car/drive" ctrlrange="-1 1" ctrllimited="true" gainprm="8164.8"/>
    <general name="car/steering" joint="car/steer_fl" ctrlrange="-0.61 0.61" ctrllimited="true" biastype="affine" gainprm="5988.02" biasprm="0 -5988.02"/>
    <general name="car/brake" tendon="car/brakes" ctrlrange="0 1" ctrllimited="true" forcelimited="true" forcerange="-2000 2000" gaintype="affine" gainprm="0 0 -25"/>
  </actuator>
</mujoco>
