<mujoco model="truck">
  <compiler angle="radian"/>

  <option timestep="0.005"/>

  <worldbody>
    <geom name="floor" size="50 50 1" type="plane" group="2" rgba="0.35 0.35 0.35 1"/>
    <light pos="0 0 20"/>
    <body name="truck" pos="0 0 1.95">
      <inertial pos="0 0 0" mass="12000" diaginertia="14000 80000 82000"/>
      <joint name="truck/free" type="free"/>
      <geom name="truck/collision" size="4.25 1.25 1.7" pos="0.1 0 0.025" type="box" contype="2" conaffinity="2" rgba="1 0 0 0" mass="0"/>
      <geom name="truck/frame" size="4.25 1.125 0.25" pos="0.1 0 -1.425" type="box" contype="0" conaffinity="0" group="1" rgba="0.2 0.2 0.2 1" mass="0"/>
      <geom name="truck/cab" size="1.0625 1.25 1.11" pos="3.2875 0 -0.065" type="box" contype="0" conaffinity="0" group="1" rgba="0.85 0.85 0.82 1" mass="0"/>
      <geom name="truck/windscreen" size="0.02 1.0625 0.35" pos="4.35 0 0.545" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.12 0.15 1" mass="0"/>
      <geom name="truck/cargo" size="3.1125 1.25 1.45" pos="-1.0375 0 0.275" type="box" contype="0" conaffinity="0" group="1" rgba="0.95 0.95 0.95 1" mass="0"/>
      <geom name="truck/wheel_fl" size="0.5 0.15" pos="2.6 1.025 -1.45" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
      <geom name="truck/wheel_fr" size="0.5 0.15" pos="2.6 -1.025 -1.45" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
      <geom name="truck/wheel_rl" size="0.5 0.15" pos="-2.4 0.925 -1.45" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
      <geom name="truck/wheel_rr" size="0.5 0.15" pos="-2.4 -0.925 -1.45" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
      <geom name="truck/lidar_base" size="0.12 0.12 0.07" pos="0 0 1.795" type="box" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
      <site name="truck/suspension_fl" size="0.03" pos="2.6 1.025 -1.29715" quat="0 1 0 0" group="3"/>
      <site name="truck/suspension_fr" size="0.03" pos="2.6 -1.025 -1.29715" quat="0 1 0 0" group="3"/>
      <site name="truck/suspension_rl" size="0.03" pos="-2.4 0.925 -1.29715" quat="0 1 0 0" group="3"/>
      <site name="truck/suspension_rr" size="0.03" pos="-2.4 -0.925 -1.29715" quat="0 1 0 0" group="3"/>
      <site name="truck/lidar" size="0.08" pos="0 0 1.875" group="3"/>
    </body>
  </worldbody>
</mujoco>
