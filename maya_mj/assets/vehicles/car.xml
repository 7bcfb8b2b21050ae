<mujoco model="car">
  <compiler angle="radian"/>

  <worldbody>
    <geom name="floor" size="200 200 1" type="plane" conaffinity="5" rgba="0.35 0.35 0.35 1"/>
    <light pos="0 0 20"/>
    <body name="car" pos="0 0 0.55">
      <inertial pos="0 0 0" mass="1300" diaginertia="600 2500 2900"/>
      <joint name="car/free" type="free"/>
      <geom name="car/collision" size="2.3 0.925 0.725" pos="0.025 0 0.362" type="box" contype="2" conaffinity="2" rgba="1 0 0 0" mass="0"/>
      <geom name="car/body" size="2.3 0.925 0.3625" pos="0.025 0 -0.0005" type="box" contype="0" conaffinity="0" group="1" rgba="0.15 0.35 0.75 1" mass="0"/>
      <geom name="car/cabin" size="1.15 0.851 0.3625" pos="-0.343 0 0.7245" type="box" contype="0" conaffinity="0" group="1" rgba="0.15 0.35 0.75 1" mass="0"/>
      <geom name="car/windscreen" size="0.02 0.78625 0.29" pos="0.807 0 0.7245" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.12 0.15 1" mass="0"/>
      <body name="car/upright_fl" pos="1.475 0.79 -0.21">
        <inertial pos="0 0 0" mass="20" diaginertia="0.5 0.5 0.5"/>
        <joint name="car/suspension_fl" type="slide" stiffness="25000" range="-0.175052 0.124948" springref="-0.124948" damping="3500" limited="true"/>
        <joint name="car/steer_fl" range="-0.61 0.61" damping="241.998" limited="true"/>
        <body name="car/wheel_fl" pos="-0.025 0 0">
          <inertial pos="0 0 0" mass="30" diaginertia="1.445 2.89 1.445"/>
          <joint name="car/spin_fl" damping="0.05" frictionloss="14.746" axis="0 1 0"/>
          <geom name="car/tyre_fl" size="0.34 0.1225 0.34" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="1.02 0.01 0" solref="0.0390681" rgba="0 0 0 0" mass="0"/>
          <geom name="car/wheel_fl" size="0.34 0.1225" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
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
          <geom name="car/wheel_fr" size="0.34 0.1225" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
        </body>
      </body>
      <body name="car/upright_rl" pos="-1.4 0.79 -0.21">
        <inertial pos="0 0 0" mass="20" diaginertia="0.5 0.5 0.5"/>
        <joint name="car/suspension_rl" type="slide" stiffness="25000" range="-0.169888 0.130112" springref="-0.130112" damping="3500" limited="true"/>
        <body name="car/wheel_rl">
          <inertial pos="0 0 0" mass="30" diaginertia="1.445 2.89 1.445"/>
          <joint name="car/spin_rl" damping="0.05" frictionloss="15.2726" axis="0 1 0"/>
          <geom name="car/tyre_rl" size="0.34 0.1225 0.34" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="1.02 0.01 0" solref="0.0390681" rgba="0 0 0 0" mass="0"/>
          <geom name="car/wheel_rl" size="0.34 0.1225" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
        </body>
      </body>
      <body name="car/upright_rr" pos="-1.4 -0.79 -0.21">
        <inertial pos="0 0 0" mass="20" diaginertia="0.5 0.5 0.5"/>
        <joint name="car/suspension_rr" type="slide" stiffness="25000" range="-0.169888 0.130112" springref="-0.130112" damping="3500" limited="true"/>
        <body name="car/wheel_rr">
          <inertial pos="0 0 0" mass="30" diaginertia="1.445 2.89 1.445"/>
          <joint name="car/spin_rr" damping="0.05" frictionloss="15.2726" axis="0 1 0"/>
          <geom name="car/tyre_rr" size="0.34 0.1225 0.34" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="1.02 0.01 0" solref="0.0390681" rgba="0 0 0 0" mass="0"/>
          <geom name="car/wheel_rr" size="0.34 0.1225" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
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
