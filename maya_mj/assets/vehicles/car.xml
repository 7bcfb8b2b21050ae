<mujoco model="car">
  <compiler angle="radian"/>

  <option timestep="0.005"/>

  <worldbody>
    <geom name="floor" size="50 50 1" type="plane" group="2" rgba="0.35 0.35 0.35 1"/>
    <light pos="0 0 20"/>
    <body name="car" pos="0 0 0.55">
      <inertial pos="0 0 0" mass="1500" diaginertia="600 2500 2900"/>
      <joint name="car/free" type="free"/>
      <geom name="car/collision" size="2.3 0.925 0.725" pos="0.025 0 0.362" type="box" contype="2" conaffinity="2" rgba="1 0 0 0" mass="0"/>
      <geom name="car/body" size="2.3 0.925 0.3625" pos="0.025 0 -0.0005" type="box" contype="0" conaffinity="0" group="1" rgba="0.15 0.35 0.75 1" mass="0"/>
      <geom name="car/cabin" size="1.15 0.851 0.3625" pos="-0.343 0 0.7245" type="box" contype="0" conaffinity="0" group="1" rgba="0.15 0.35 0.75 1" mass="0"/>
      <geom name="car/windscreen" size="0.02 0.78625 0.29" pos="0.807 0 0.7245" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.12 0.15 1" mass="0"/>
      <geom name="car/wheel_fl" size="0.34 0.1225" pos="1.45 0.79 -0.21" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
      <geom name="car/wheel_fr" size="0.34 0.1225" pos="1.45 -0.79 -0.21" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
      <geom name="car/wheel_rl" size="0.34 0.1225" pos="-1.4 0.79 -0.21" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
      <geom name="car/wheel_rr" size="0.34 0.1225" pos="-1.4 -0.79 -0.21" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
      <geom name="car/lidar_base" size="0.12 0.12 0.07" pos="0 0 1.157" type="box" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
      <site name="car/suspension_fl" size="0.03" pos="1.45 0.79 -0.05715" quat="0 1 0 0" group="3"/>
      <site name="car/suspension_fr" size="0.03" pos="1.45 -0.79 -0.05715" quat="0 1 0 0" group="3"/>
      <site name="car/suspension_rl" size="0.03" pos="-1.4 0.79 -0.05715" quat="0 1 0 0" group="3"/>
      <site name="car/suspension_rr" size="0.03" pos="-1.4 -0.79 -0.05715" quat="0 1 0 0" group="3"/>
      <site name="car/lidar" size="0.08" pos="0 0 1.237" group="3"/>
    </body>
  </worldbody>
</mujoco>
