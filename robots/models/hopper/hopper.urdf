<?xml version="1.0"?>
<!-- One-leg hopper of ../shared/reference/benchmarks.md: body mb = 1 (I = 0.05) at the hip, world-frame leg
     angle theta, leg length r; the leg's rotational inertia Il = 0.05 rides on the foot body (mf = 0.1),
     which rotates with theta only, so H(q) is exactly the benchmark's.
     Planar convention: the model lives in the x-z plane; revolute axes are "0 -1 0" so that
     positive angles are counter-clockwise with x forward and z up. -->
<robot name="hopper">
  <link name="world">
  </link>
  <joint name="x" type="prismatic">
    <parent link="world"/>
    <child link="carriage_x"/>
    <origin xyz="0 0 0" rpy="0 0.0 0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <link name="carriage_x">
  </link>
  <joint name="z" type="prismatic">
    <parent link="carriage_x"/>
    <child link="hip"/>
    <origin xyz="0 0 0" rpy="0 0.0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="hip">
  </link>
  <joint name="beta" type="revolute">
    <parent link="hip"/>
    <child link="body"/>
    <origin xyz="0 0 0" rpy="0 0.0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.5" upper="0.5" effort="100" velocity="100"/>
  </joint>
  <link name="body">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/>
    </inertial>
  </link>
  <joint name="theta" type="revolute">
    <parent link="hip"/>
    <child link="leg"/>
    <origin xyz="0 0 0" rpy="0 0.0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.0" upper="1.0" effort="100" velocity="100"/>
  </joint>
  <link name="leg">
  </link>
  <joint name="r" type="prismatic">
    <parent link="leg"/>
    <child link="foot"/>
    <origin xyz="0 0 0" rpy="0 0.0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.3" upper="0.7" effort="100" velocity="100"/>
  </joint>
  <link name="foot">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/>
    </inertial>
  </link>
</robot>
