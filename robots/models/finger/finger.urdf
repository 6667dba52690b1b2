<?xml version="1.0"?>
<!-- Two-link finger and a pinned ellipse (paper section 4.1), after the DeepMind Control Suite finger:
     pivot (-0.2, 0.4), proximal 0.17 (r 0.03), distal from 0.18 along, 0.16 (r 0.028), range +-110 deg,
     spinner hinge (0.2, 0.4). Masses are ours: 0.6, 0.45 kg (slender rods), ellipse 0.5 kg, 0.12 x 0.06.
     Planar convention: the model lives in the x-z plane; revolute axes are "0 -1 0" so that
     positive angles are counter-clockwise with x forward and z up. -->
<robot name="finger">
  <link name="world">
  </link>
  <joint name="proximal" type="revolute">
    <parent link="world"/>
    <child link="proximal"/>
    <origin xyz="-0.2 0 0.4" rpy="0 0.0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.9199" upper="1.9199" effort="2.0" velocity="20"/>
  </joint>
  <link name="proximal">
    <inertial>
      <origin xyz="0 0 -0.085" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.001445" ixy="0" ixz="0" iyy="0.001445" iyz="0" izz="0.001445"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.085" rpy="0 0 0"/>
      <geometry><capsule radius="0.03" length="0.17"/></geometry>
    </collision>
  </link>
  <joint name="distal" type="revolute">
    <parent link="proximal"/>
    <child link="distal"/>
    <origin xyz="0 0 -0.18" rpy="0 0.0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.9199" upper="1.9199" effort="2.0" velocity="20"/>
  </joint>
  <link name="distal">
    <inertial>
      <origin xyz="0 0 -0.08" rpy="0 0 0"/>
      <mass value="0.45"/>
      <inertia ixx="0.00096" ixy="0" ixz="0" iyy="0.00096" iyz="0" izz="0.00096"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.08" rpy="0 0 0"/>
      <geometry><capsule radius="0.028" length="0.16"/></geometry>
    </collision>
  </link>
  <joint name="spinner" type="continuous">
    <parent link="world"/>
    <child link="spinner"/>
    <origin xyz="0.2 0 0.4" rpy="0 0.0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <link name="spinner">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00225" ixy="0" ixz="0" iyy="0.00225" iyz="0" izz="0.00225"/>
    </inertial>
  </link>
</robot>
