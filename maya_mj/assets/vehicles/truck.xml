<mujoco model="truck">
  <compiler angle="radian"/>

  <worldbody>
    <geom name="floor" size="200 200 1" type="plane" conaffinity="5" rgba="0.35 0.35 0.35 1"/>
    <light pos="0 0 20"/>
    <body name="truck" pos="0 0 1.95">
      <inertial pos="0 0 0" mass="11400" diaginertia="14000 80000 82000"/>
      <joint name="truck/free" type="free"/>
      <geom name="truck/collision" size="4.25 1.25 1.7" pos="0.1 0 0.025" type="box" contype="2" conaffinity="2" rgba="1 0 0 0" mass="0"/>
      <geom name="truck/frame" size="4.25 0.625 0.25" pos="0.1 0 -1.425" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
      <geom name="truck/cab" size="1.0525 1.25 0.81" pos="3.2775 0 -0.365" type="box" contype="0" conaffinity="0" group="1" rgba="0.06 0.06 0.07 1" mass="0"/>
      <geom name="truck/windscreen" size="0.9875 1.2125 0.24" pos="3.3125 0 0.685" type="box" contype="0" conaffinity="0" group="1" rgba="0.08 0.1 0.13 1" mass="0"/>
      <geom name="truck/cab_roof" size="1.0225 1.25 0.06" pos="3.2475 0 0.985" type="box" contype="0" conaffinity="0" group="1" rgba="0.06 0.06 0.07 1" mass="0"/>
      <geom name="truck/cargo" size="3.1125 1.25 1.45" pos="-1.0375 0 0.275" type="box" contype="0" conaffinity="0" group="1" rgba="0.95 0.95 0.95 1" mass="0"/>
      <geom name="truck/bumper_front" size="0.05 1.2125 0.125" pos="4.3 0 -1.55" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
      <geom name="truck/bumper_rear" size="0.05 1.2125 0.09" pos="-4.1 0 -1.585" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
      <geom name="truck/lamp_head_left" size="0.02 0.175 0.045" pos="4.33 0.8 -1.03" type="box" contype="0" conaffinity="0" group="1" rgba="0.85 0.85 0.8 1" mass="0"/>
      <geom name="truck/lamp_head_right" size="0.02 0.175 0.045" pos="4.33 -0.8 -1.03" type="box" contype="0" conaffinity="0" group="1" rgba="0.85 0.85 0.8 1" mass="0"/>
      <geom name="truck/lamp_signal_front_left" size="0.02 0.10625 0.045" pos="4.33 1.10625 -1.03" type="box" contype="0" conaffinity="0" group="1" rgba="0.45 0.28 0.05 1" mass="0"/>
      <geom name="truck/lamp_signal_front_right" size="0.02 0.10625 0.045" pos="4.33 -1.10625 -1.03" type="box" contype="0" conaffinity="0" group="1" rgba="0.45 0.28 0.05 1" mass="0"/>
      <geom name="truck/lamp_brake_left" size="0.02 0.175 0.045" pos="-4.13 0.8 -1.03" type="box" contype="0" conaffinity="0" group="1" rgba="0.35 0.02 0.02 1" mass="0"/>
      <geom name="truck/lamp_brake_right" size="0.02 0.175 0.045" pos="-4.13 -0.8 -1.03" type="box" contype="0" conaffinity="0" group="1" rgba="0.35 0.02 0.02 1" mass="0"/>
      <geom name="truck/lamp_signal_rear_left" size="0.02 0.10625 0.045" pos="-4.13 1.10625 -1.03" type="box" contype="0" conaffinity="0" group="1" rgba="0.45 0.28 0.05 1" mass="0"/>
      <geom name="truck/lamp_signal_rear_right" size="0.02 0.10625 0.045" pos="-4.13 -1.10625 -1.03" type="box" contype="0" conaffinity="0" group="1" rgba="0.45 0.28 0.05 1" mass="0"/>
      <site name="truck/dash_mount" size="0.03" pos="4.3 0 0.685" group="3"/>
      <body name="truck/upright_fl" pos="2.65 1.025 -1.45">
        <inertial pos="0 0 0" mass="60" diaginertia="0.5 0.5 0.5"/>
        <joint name="truck/suspension_fl" type="slide" stiffness="200000" range="-0.166094 0.133906" springref="-0.133906" damping="30000" limited="true"/>
        <joint name="truck/steer_fl" range="-0.6 0.6" damping="1176.15" limited="true"/>
        <body name="truck/wheel_fl" pos="-0.05 0 0">
          <inertial pos="0 0 0" mass="90" diaginertia="9.375 18.75 9.375"/>
          <joint name="truck/spin_fl" damping="0.05" frictionloss="98.8848" axis="0 1 0"/>
          <geom name="truck/tyre_fl" size="0.5 0.15 0.5" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="0.8 0.01 0" solref="0.111714" rgba="0 0 0 0" mass="0"/>
          <geom name="truck/wheel_fl" size="0.5 0.15" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.04 0.04 0.04 1" mass="0"/>
          <geom name="truck/wheel_fl/hub" size="0.31 0.154" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.62 0.63 0.66 1" mass="0"/>
          <geom name="truck/wheel_fl/spoke0" size="0.3 0.158 0.03" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
          <geom name="truck/wheel_fl/spoke1" size="0.3 0.158 0.03" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
        </body>
      </body>
      <body name="truck/upright_fr" pos="2.65 -1.025 -1.45">
        <inertial pos="0 0 0" mass="60" diaginertia="0.5 0.5 0.5"/>
        <joint name="truck/suspension_fr" type="slide" stiffness="200000" range="-0.166094 0.133906" springref="-0.133906" damping="30000" limited="true"/>
        <joint name="truck/steer_fr" range="-0.6 0.6" damping="1176.15" limited="true"/>
        <body name="truck/wheel_fr" pos="-0.05 0 0">
          <inertial pos="0 0 0" mass="90" diaginertia="9.375 18.75 9.375"/>
          <joint name="truck/spin_fr" damping="0.05" frictionloss="98.8848" axis="0 1 0"/>
          <geom name="truck/tyre_fr" size="0.5 0.15 0.5" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="0.8 0.01 0" solref="0.111714" rgba="0 0 0 0" mass="0"/>
          <geom name="truck/wheel_fr" size="0.5 0.15" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.04 0.04 0.04 1" mass="0"/>
          <geom name="truck/wheel_fr/hub" size="0.31 0.154" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.62 0.63 0.66 1" mass="0"/>
          <geom name="truck/wheel_fr/spoke0" size="0.3 0.158 0.03" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
          <geom name="truck/wheel_fr/spoke1" size="0.3 0.158 0.03" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
        </body>
      </body>
      <body name="truck/upright_rl" pos="-2.4 0.925 -1.45">
        <inertial pos="0 0 0" mass="60" diaginertia="0.5 0.5 0.5"/>
        <joint name="truck/suspension_rl" type="slide" stiffness="200000" range="-0.154321 0.145679" springref="-0.145679" damping="30000" limited="true"/>
        <body name="truck/wheel_rl">
          <inertial pos="0 0 0" mass="90" diaginertia="9.375 18.75 9.375"/>
          <joint name="truck/spin_rl" damping="0.05" frictionloss="107.125" axis="0 1 0"/>
          <geom name="truck/tyre_rl" size="0.5 0.15 0.5" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="0.8 0.01 0" solref="0.111714" rgba="0 0 0 0" mass="0"/>
          <geom name="truck/wheel_rl" size="0.5 0.15" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.04 0.04 0.04 1" mass="0"/>
          <geom name="truck/wheel_rl/hub" size="0.31 0.154" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.62 0.63 0.66 1" mass="0"/>
          <geom name="truck/wheel_rl/spoke0" size="0.3 0.158 0.03" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
          <geom name="truck/wheel_rl/spoke1" size="0.3 0.158 0.03" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
        </body>
      </body>
      <body name="truck/upright_rr" pos="-2.4 -0.925 -1.45">
        <inertial pos="0 0 0" mass="60" diaginertia="0.5 0.5 0.5"/>
        <joint name="truck/suspension_rr" type="slide" stiffness="200000" range="-0.154321 0.145679" springref="-0.145679" damping="30000" limited="true"/>
        <body name="truck/wheel_rr">
          <inertial pos="0 0 0" mass="90" diaginertia="9.375 18.75 9.375"/>
          <joint name="truck/spin_rr" damping="0.05" frictionloss="107.125" axis="0 1 0"/>
          <geom name="truck/tyre_rr" size="0.5 0.15 0.5" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="0.8 0.01 0" solref="0.111714" rgba="0 0 0 0" mass="0"/>
          <geom name="truck/wheel_rr" size="0.5 0.15" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.04 0.04 0.04 1" mass="0"/>
          <geom name="truck/wheel_rr/hub" size="0.31 0.154" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.62 0.63 0.66 1" mass="0"/>
          <geom name="truck/wheel_rr/spoke0" size="0.3 0.158 0.03" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
          <geom name="truck/wheel_rr/spoke1" size="0.3 0.158 0.03" quat="0.707107 0 0.707107 0" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.1 0.11 1" mass="0"/>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <fixed name="truck/anti_roll_front" stiffness="59488.4" springlength="0">
      <joint joint="truck/suspension_fl" coef="1"/>
      <joint joint="truck/suspension_fr" coef="-1"/>
    </fixed>
    <fixed name="truck/anti_roll_rear" stiffness="116874" springlength="0">
      <joint joint="truck/suspension_rl" coef="1"/>
      <joint joint="truck/suspension_rr" coef="-1"/>
    </fixed>
    <fixed name="truck/drive" springlength="0">
      <joint joint="truck/spin_rl" coef="0.5"/>
      <joint joint="truck/spin_rr" coef="0.5"/>
    </fixed>
    <fixed name="truck/brakes" springlength="0">
      <joint joint="truck/spin_fl" coef="1"/>
      <joint joint="truck/spin_fr" coef="1"/>
      <joint joint="truck/spin_rl" coef="0.8"/>
      <joint joint="truck/spin_rr" coef="0.8"/>
    </fixed>
  </tendon>

  <equality>
    <joint name="truck/steering_link" joint1="truck/steer_fr" joint2="truck/steer_fl"/>
  </equality>

  <actuator>
    <general name="truck/throttle" tendon="truck/drive" ctrlrange="-1 1" ctrllimited="true" gainprm="21542.4"/>
    <general name="truck/steering" joint="truck/steer_fl" ctrlrange="-0.6 0.6" ctrllimited="true" biastype="affine" gainprm="33333.3" biasprm="0 -33333.3"/>
    <general name="truck/brake" tendon="truck/brakes" ctrlrange="0 1" ctrllimited="true" forcelimited="true" forcerange="-9000 9000" gaintype="affine" gainprm="0 0 -137.195"/>
  </actuator>
</mujoco>
