<mujoco model="suv">
  <compiler angle="radian"/>

  <asset>
    <mesh name="body0_c45c2d48" vertex="-1.99 0.965 0.571432 -2.3498 0.965 0.575 -2.495 0.965 0.449 -2.495 0.965 -0.541 -1.99 0.965 -0.541 -1.99 -0.965 0.571432 -2.3498 -0.965 0.575 -2.495 -0.965 0.449 -2.495 -0.965 -0.541 -1.99 -0.965 -0.541" face="2 1 0 3 2 0 4 3 0 6 7 5 7 8 5 8 9 5 6 5 0 1 6 0 7 6 1 2 7 1 8 7 2 3 8 2 9 8 3 4 9 3 5 9 4 0 5 4"/>
    <mesh name="body1_30ab7359" vertex="-1.11 0.965 0.562704 -1.99 0.965 0.571432 -1.99 0.965 0.04 -1.11 0.965 0.04 -1.11 -0.965 0.562704 -1.99 -0.965 0.571432 -1.99 -0.965 0.04 -1.11 -0.965 0.04" face="2 1 0 3 2 0 5 6 4 6 7 4 5 4 0 1 5 0 6 5 1 2 6 1 7 6 2 3 7 2 4 7 3 0 4 3"/>
    <mesh name="body2_8fdfdd0f" vertex="0.96 0.965 0.542176 -1.11 0.965 0.562704 -1.11 0.965 -0.541 0.96 0.965 -0.541 0.96 -0.965 0.542176 -1.11 -0.965 0.562704 -1.11 -0.965 -0.541 0.96 -0.965 -0.541" face="2 1 0 3 2 0 5 6 4 6 7 4 5 4 0 1 5 0 6 5 1 2 6 1 7 6 2 3 7 2 4 7 3 0 4 3"/>
    <mesh name="body3_52864c3d" vertex="1.84 0.965 0.476543 1.2802 0.965 0.539 0.96 0.965 0.542176 0.96 0.965 0.04 1.84 0.965 0.04 1.84 -0.965 0.476543 1.2802 -0.965 0.539 0.96 -0.965 0.542176 0.96 -0.965 0.04 1.84 -0.965 0.04" face="2 1 0 3 2 0 4 3 0 6 7 5 7 8 5 8 9 5 6 5 0 1 6 0 7 6 1 2 7 1 8 7 2 3 8 2 9 8 3 4 9 3 5 9 4 0 5 4"/>
    <mesh name="body4_55761a86" vertex="2.345 0.965 -0.541 2.345 0.965 0.215 2.2482 0.965 0.431 1.84 0.965 0.476543 1.84 0.965 -0.541 2.345 -0.965 -0.541 2.345 -0.965 0.215 2.2482 -0.965 0.431 1.84 -0.965 0.476543 1.84 -0.965 -0.541" face="2 1 0 3 2 0 4 3 0 6 7 5 7 8 5 8 9 5 6 5 0 1 6 0 7 6 1 2 7 1 8 7 2 3 8 2 9 8 3 4 9 3 5 9 4 0 5 4"/>
    <mesh name="greenhouse_1dabb89c" vertex="1.3286 0.85995 0.503 0.409 0.8229 1.187 0.2154 0.820463 1.232 -2.2046 0.820463 1.232 -2.3498 0.823875 1.169 -2.4224 0.85995 0.503 1.3286 -0.85995 0.503 0.409 -0.8229 1.187 0.2154 -0.820463 1.232 -2.2046 -0.820463 1.232 -2.3498 -0.823875 1.169 -2.4224 -0.85995 0.503" face="2 1 0 3 2 0 4 3 0 5 4 0 7 8 6 8 9 6 9 10 6 10 11 6 7 6 0 1 7 0 8 7 1 2 8 1 9 8 2 3 9 2 10 9 3 4 10 3 11 10 4 5 11 4 6 11 5 0 6 5"/>
  </asset>

  <worldbody>
    <geom name="floor" size="200 200 1" type="plane" conaffinity="5" rgba="0.35 0.35 0.35 1"/>
    <light pos="0 0 20"/>
    <body name="suv" pos="0 0 0.75">
      <inertial pos="0 0 0" mass="1980" diaginertia="900 3600 3900"/>
      <joint name="suv/free" type="free"/>
      <geom name="suv/collision" size="2.45 0.975 0.9" pos="-0.075 0 0.359" type="box" contype="2" conaffinity="2" rgba="1 0 0 0" mass="0"/>
      <geom name="suv/body0" pos="5.77316e-15 0 -2.08167e-17" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.92 0.92 0.9 1" mass="0" mesh="body0_c45c2d48"/>
      <geom name="suv/body1" pos="9.54792e-15 0 -1.88738e-15" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.92 0.92 0.9 1" mass="0" mesh="body1_30ab7359"/>
      <geom name="suv/body2" pos="6.245e-16 0 -4.59702e-17" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.92 0.92 0.9 1" mass="0" mesh="body2_8fdfdd0f"/>
      <geom name="suv/body3" pos="-7.32747e-15 0 -1.4988e-15" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.92 0.92 0.9 1" mass="0" mesh="body3_52864c3d"/>
      <geom name="suv/body4" pos="-5.77316e-15 0 1.45717e-16" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.92 0.92 0.9 1" mass="0" mesh="body4_55761a86"/>
      <geom name="suv/greenhouse" pos="6.32827e-15 0 -7.10543e-15" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="1" rgba="0.08 0.1 0.13 1" mass="0" mesh="greenhouse_1dabb89c"/>
      <geom name="suv/roof" size="1.2826 0.824 0.0225" pos="-0.9704 0 1.2365" type="box" contype="0" conaffinity="0" group="1" rgba="0.92 0.92 0.9 1" mass="0"/>
      <geom name="suv/pillar0" size="0.04 0.9215 0.3915" pos="-0.317 0 0.8405" type="box" contype="0" conaffinity="0" group="1" rgba="0.92 0.92 0.9 1" mass="0"/>
      <geom name="suv/pillar1" size="0.04 0.9215 0.3915" pos="-1.4302 0 0.8405" type="box" contype="0" conaffinity="0" group="1" rgba="0.92 0.92 0.9 1" mass="0"/>
      <geom name="suv/bumper_front" size="0.06 0.94575 0.135" pos="2.315 0 -0.316" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
      <geom name="suv/bumper_rear" size="0.06 0.94575 0.135" pos="-2.465 0 -0.316" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
      <geom name="suv/lamp_head_left" size="0.02 0.1365 0.045" pos="2.355 0.624 0.368" type="box" contype="0" conaffinity="0" group="1" rgba="0.85 0.85 0.8 1" mass="0"/>
      <geom name="suv/lamp_head_right" size="0.02 0.1365 0.045" pos="2.355 -0.624 0.368" type="box" contype="0" conaffinity="0" group="1" rgba="0.85 0.85 0.8 1" mass="0"/>
      <geom name="suv/lamp_signal_front_left" size="0.02 0.082875 0.045" pos="2.355 0.862875 0.368" type="box" contype="0" conaffinity="0" group="1" rgba="0.45 0.28 0.05 1" mass="0"/>
      <geom name="suv/lamp_signal_front_right" size="0.02 0.082875 0.045" pos="2.355 -0.862875 0.368" type="box" contype="0" conaffinity="0" group="1" rgba="0.45 0.28 0.05 1" mass="0"/>
      <geom name="suv/lamp_brake_left" size="0.02 0.1365 0.045" pos="-2.505 0.624 0.368" type="box" contype="0" conaffinity="0" group="1" rgba="0.35 0.02 0.02 1" mass="0"/>
      <geom name="suv/lamp_brake_right" size="0.02 0.1365 0.045" pos="-2.505 -0.624 0.368" type="box" contype="0" conaffinity="0" group="1" rgba="0.35 0.02 0.02 1" mass="0"/>
      <geom name="suv/lamp_signal_rear_left" size="0.02 0.082875 0.045" pos="-2.505 0.862875 0.368" type="box" contype="0" conaffinity="0" group="1" rgba="0.45 0.28 0.05 1" mass="0"/>
      <geom name="suv/lamp_signal_rear_right" size="0.02 0.082875 0.045" pos="-2.505 -0.862875 0.368" type="box" contype="0" conaffinity="0" group="1" rgba="0.45 0.28 0.05 1" mass="0"/>
      <site name="suv/dash_mount" size="0.03" pos="0.8688 0 0.845" group="3"/>
      <body name="suv/upright_fl" pos="1.43 0.825 -0.37">
        <inertial pos="0 0 0" mass="22" diaginertia="0.5 0.5 0.5"/>
        <joint name="suv/suspension_fl" type="slide" stiffness="36000" range="-0.157492 0.142508" springref="-0.142508" damping="5000" limited="true"/>
        <joint name="suv/steer_fl" range="-0.61 0.61" damping="282.158" limited="true"/>
        <body name="suv/wheel_fl" pos="-0.03 0 0">
          <inertial pos="0 0 0" mass="33" diaginertia="1.9855 3.971 1.9855"/>
          <joint name="suv/spin_fl" damping="0.05" frictionloss="30.1636" axis="0 1 0"/>
          <geom name="suv/tyre_fl" size="0.38 0.1275 0.38" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="0.93 0.01 0" solref="0.0480819" rgba="0 0 0 0" mass="0"/>
          <geom name="suv/wheel_fl" size="0.38 0.1275" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.04 0.04 0.04 1" mass="0"/>
          <geom name="suv/wheel_fl/hub" size="0.2356 0.1315" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.62 0.63 0.66 1" mass="0"/>
          <geom name="suv/wheel_fl/spoke0" size="0.228 0.1355 0.0228" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
          <geom name="suv/wheel_fl/spoke1" size="0.228 0.1355 0.0228" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
        </body>
      </body>
      <body name="suv/upright_fr" pos="1.43 -0.825 -0.37">
        <inertial pos="0 0 0" mass="22" diaginertia="0.5 0.5 0.5"/>
        <joint name="suv/suspension_fr" type="slide" stiffness="36000" range="-0.157492 0.142508" springref="-0.142508" damping="5000" limited="true"/>
        <joint name="suv/steer_fr" range="-0.61 0.61" damping="282.158" limited="true"/>
        <body name="suv/wheel_fr" pos="-0.03 0 0">
          <inertial pos="0 0 0" mass="33" diaginertia="1.9855 3.971 1.9855"/>
          <joint name="suv/spin_fr" damping="0.05" frictionloss="30.1636" axis="0 1 0"/>
          <geom name="suv/tyre_fr" size="0.38 0.1275 0.38" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="0.93 0.01 0" solref="0.0480819" rgba="0 0 0 0" mass="0"/>
          <geom name="suv/wheel_fr" size="0.38 0.1275" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.04 0.04 0.04 1" mass="0"/>
          <geom name="suv/wheel_fr/hub" size="0.2356 0.1315" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.62 0.63 0.66 1" mass="0"/>
          <geom name="suv/wheel_fr/spoke0" size="0.228 0.1355 0.0228" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
          <geom name="suv/wheel_fr/spoke1" size="0.228 0.1355 0.0228" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
        </body>
      </body>
      <body name="suv/upright_rl" pos="-1.55 0.825 -0.37">
        <inertial pos="0 0 0" mass="22" diaginertia="0.5 0.5 0.5"/>
        <joint name="suv/suspension_rl" type="slide" stiffness="36000" range="-0.172733 0.127267" springref="-0.127267" damping="5000" limited="true"/>
        <body name="suv/wheel_rl">
          <inertial pos="0 0 0" mass="33" diaginertia="1.9855 3.971 1.9855"/>
          <joint name="suv/spin_rl" damping="0.05" frictionloss="27.2445" axis="0 1 0"/>
          <geom name="suv/tyre_rl" size="0.38 0.1275 0.38" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="0.93 0.01 0" solref="0.0480819" rgba="0 0 0 0" mass="0"/>
          <geom name="suv/wheel_rl" size="0.38 0.1275" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.04 0.04 0.04 1" mass="0"/>
          <geom name="suv/wheel_rl/hub" size="0.2356 0.1315" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.62 0.63 0.66 1" mass="0"/>
          <geom name="suv/wheel_rl/spoke0" size="0.228 0.1355 0.0228" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
          <geom name="suv/wheel_rl/spoke1" size="0.228 0.1355 0.0228" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
        </body>
      </body>
      <body name="suv/upright_rr" pos="-1.55 -0.825 -0.37">
        <inertial pos="0 0 0" mass="22" diaginertia="0.5 0.5 0.5"/>
        <joint name="suv/suspension_rr" type="slide" stiffness="36000" range="-0.172733 0.127267" springref="-0.127267" damping="5000" limited="true"/>
        <body name="suv/wheel_rr">
          <inertial pos="0 0 0" mass="33" diaginertia="1.9855 3.971 1.9855"/>
          <joint name="suv/spin_rr" damping="0.05" frictionloss="27.2445" axis="0 1 0"/>
          <geom name="suv/tyre_rr" size="0.38 0.1275 0.38" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="0.93 0.01 0" solref="0.0480819" rgba="0 0 0 0" mass="0"/>
          <geom name="suv/wheel_rr" size="0.38 0.1275" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.04 0.04 0.04 1" mass="0"/>
          <geom name="suv/wheel_rr/hub" size="0.2356 0.1315" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.62 0.63 0.66 1" mass="0"/>
          <geom name="suv/wheel_rr/spoke0" size="0.228 0.1355 0.0228" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
          <geom name="suv/wheel_rr/spoke1" size="0.228 0.1355 0.0228" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <fixed name="suv/anti_roll_front" stiffness="18365.5" springlength="0">
      <joint joint="suv/suspension_fl" coef="1"/>
      <joint joint="suv/suspension_fr" coef="-1"/>
    </fixed>
    <fixed name="suv/anti_roll_rear" stiffness="7346.19" springlength="0">
      <joint joint="suv/suspension_rl" coef="1"/>
      <joint joint="suv/suspension_rr" coef="-1"/>
    </fixed>
    <fixed name="suv/drive" springlength="0">
      <joint joint="suv/spin_fl" coef="0.2"/>
      <joint joint="suv/spin_fr" coef="0.2"/>
      <joint joint="suv/spin_rl" coef="0.3"/>
      <joint joint="suv/spin_rr" coef="0.3"/>
    </fixed>
    <fixed name="suv/brakes" springlength="0">
      <joint joint="suv/spin_fl" coef="1"/>
      <joint joint="suv/spin_fr" coef="1"/>
      <joint joint="suv/spin_rl" coef="0.6"/>
      <joint joint="suv/spin_rr" coef="0.6"/>
    </fixed>
  </tendon>

  <equality>
    <joint name="suv/steering_link" joint1="suv/steer_fr" joint2="suv/steer_fl"/>
  </equality>

  <actuator>
    <general name="suv/throttle" tendon="suv/drive" ctrlrange="-1 1" ctrllimited="true" gainprm="5999.8"/>
    <general name="suv/steering" joint="suv/steer_fl" ctrlrange="-0.61 0.61" ctrllimited="true" biastype="affine" gainprm="6666.67" biasprm="0 -6666.67"/>
    <general name="suv/brake" tendon="suv/brakes" ctrlrange="0 1" ctrllimited="true" forcelimited="true" forcerange="-2800 2800" gaintype="affine" gainprm="0 0 -39.1176"/>
  </actuator>
</mujoco>
