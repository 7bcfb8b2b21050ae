<mujoco model="suv">
  <compiler angle="radian"/>

  <option timestep="0.005"/>

  <worldbody>
    <geom name="floor" size="50 50 1" type="plane" group="2" rgba="0.35 0.35 0.35 1"/>
    <light pos="0 0 20"/>
    <body name="suv" pos="0 0 0.75">
      <inertial pos="0 0 0" mass="2200" diaginertia="900 3600 3900"/>
      <joint name="suv/free" type="free"/>
      <geom name="suv/collision" size="2.45 0.975 0.9" pos="-0.075 0 0.359" type="box" contype="2" conaffinity="2" rgba="1 0 0 0" mass="0"/>
      <geom name="suv/body" size="2.45 0.975 0.54" pos="-0.075 0 -0.001" type="box" contype="0" conaffinity="0" group="1" rgba="0.55 0.55 0.58 1" mass="0"/>
      <geom name="suv/cabin" size="1.715 0.897 0.36" pos="-0.663 0 0.899" type="box" contype="0" conaffinity="0" group="1" rgba="0.55 0.55 0.58 1" mass="0"/>
      <geom name="suv/windscreen" size="0.02 0.82875 0.288" pos="1.052 0 0.899" type="box" contype="0" conaffinity="0" group="1" rgba="0.1 0.12 0.15 1" mass="0"/>
      <geom name="suv/wheel_fl" size="0.38 0.1275" pos="1.4 0.825 -0.37" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
      <geom name="suv/wheel_fr" size="0.38 0.1275" pos="1.4 -0.825 -0.37" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
      <geom name="suv/wheel_rl" size="0.38 0.1275" pos="-1.55 0.825 -0.37" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
      <geom name="suv/wheel_rr" size="0.38 0.1275" pos="-1.55 -0.825 -0.37" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
      <geom name="suv/lidar_base" size="0.12 0.12 0.07" pos="0 0 1.329" type="box" contype="0" conaffinity="0" group="1" rgba="0.05 0.05 0.05 1" mass="0"/>
      <site name="suv/suspension_fl" size="0.03" pos="1.4 0.825 -0.219875" quat="0 1 0 0" group="3"/>
      <site name="suv/suspension_fr" size="0.03" pos="1.4 -0.825 -0.219875" quat="0 1 0 0" group="3"/>
      <site name="suv/suspension_rl" size="0.03" pos="-1.55 0.825 -0.219875" quat="0 1 0 0" group="3"/>
      <site name="suv/suspension_rr" size="0.03" pos="-1.55 -0.825 -0.219875" quat="0 1 0 0" group="3"/>
      <site name="suv/lidar" size="0.08" pos="0 0 1.409" group="3"/>
    </body>
  </worldbody>
</mujoco>
