<mujoco model="suv">
  <compiler angle="radian"/>

  <worldbody>
    <geom name="floor" size="200 200 1" type="plane" conaffinity="5" rgba="0.35 0.35 0.35 1"/>
    <light pos="0 0 20"/>
    <body name="suv" pos="0 0 0.75">
      <inertial pos="0 0 0" mass="1980" diaginertia="900 3600 3900"/>
      <joint name="suv/free" type="free"/>
      <geom name="suv/collision" size="2.45 0.975 0.9" pos="-0.075 0 0.359" type="box" contype="2" conaffinity="2" rgba="1 0 0 0" mass="0"/>
      <geom name="suv/body" size="2.45 0.975 0.54" pos="-0.075 0 -0.001" type="box" contype="0" conaffinity="0" group="1" rgba="0.55 0.55 0.58 1" mass="0"/>
      <geom name="suv/cabin" size="1.715 0.897 0.36" pos="-0.663 0 0.899" type="box" contype="0" conaffinity="0" group="1" rgba="0.55 0.55 0.58 1" mass="0"/>
      <geom name="suv/windscreen" size="0.02 0.82875 0.288" pos="1.052 0 0.899" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.12 0.15 1" mass="0"/>
      <body name="suv/upright_fl" pos="1.43 0.825 -0.37">
        <inertial pos="0 0 0" mass="22" diaginertia="0.5 0.5 0.5"/>
        <joint name="suv/suspension_fl" type="slide" stiffness="36000" range="-0.157492 0.142508" springref="-0.142508" damping="5000" limited="true"/>
        <joint name="suv/steer_fl" range="-0.61 0.61" damping="282.158" limited="true"/>
        <body name="suv/wheel_fl" pos="-0.03 0 0">
          <inertial pos="0 0 0" mass="33" diaginertia="1.9855 3.971 1.9855"/>
          <joint name="suv/spin_fl" damping="0.05" frictionloss="30.1636" axis="0 1 0"/>
          <geom name="suv/tyre_fl" size="0.38 0.1275 0.38" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="0.93 0.01 0" solref="0.0480819" rgba="0 0 0 0" mass="0"/>
          <geom name="suv/wheel_fl" size="0.38 0.1275" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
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
          <geom name="suv/wheel_fr" size="0.38 0.1275" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
        </body>
      </body>
      <body name="suv/upright_rl" pos="-1.55 0.825 -0.37">
        <inertial pos="0 0 0" mass="22" diaginertia="0.5 0.5 0.5"/>
        <joint name="suv/suspension_rl" type="slide" stiffness="36000" range="-0.172733 0.127267" springref="-0.127267" damping="5000" limited="true"/>
        <body name="suv/wheel_rl">
          <inertial pos="0 0 0" mass="33" diaginertia="1.9855 3.971 1.9855"/>
          <joint name="suv/spin_rl" damping="0.05" frictionloss="27.2445" axis="0 1 0"/>
          <geom name="suv/tyre_rl" size="0.38 0.1275 0.38" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="0.93 0.01 0" solref="0.0480819" rgba="0 0 0 0" mass="0"/>
          <geom name="suv/wheel_rl" size="0.38 0.1275" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
        </body>
      </body>
      <body name="suv/upright_rr" pos="-1.55 -0.825 -0.37">
        <inertial pos="0 0 0" mass="22" diaginertia="0.5 0.5 0.5"/>
        <joint name="suv/suspension_rr" type="slide" stiffness="36000" range="-0.172733 0.127267" springref="-0.127267" damping="5000" limited="true"/>
        <body name="suv/wheel_rr">
          <inertial pos="0 0 0" mass="33" diaginertia="1.9855 3.971 1.9855"/>
          <joint name="suv/spin_rr" damping="0.05" frictionloss="27.2445" axis="0 1 0"/>
          <geom name="suv/tyre_rr" size="0.38 0.1275 0.38" type="ellipsoid" contype="4" conaffinity="0" condim="6" friction="0.93 0.01 0" solref="0.0480819" rgba="0 0 0 0" mass="0"/>
          <geom name="suv/wheel_rr" size="0.38 0.1275" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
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
