<?xml version="1.0"?>
<!-- Planar gripper and ball (paper section 4.2), after Drake's 2012 examples/dev/Manipulator2D: shoulder at
     (0.5, 0.75), 5 actuated joints, left bottom finger welded at -90 deg; ball r = 0.1, 1.8 kg on a planar joint.
     Link inertias are ours: slender rods m L^2 / 12, ball 2/5 m r^2.
     Planar convention: the model lives in the x-z plane; revolute axes are "0 -1 0" so that
     positive angles are counter-clockwise with x forward and z up. -->
<robot name="gripper">
  <link name="world">
  </link>
  <joint name="shoulder" type="continuous">
    <parent link="world"/>
    <child link="upper_arm"/>
    <origin xyz="0.5 0 0.75" rpy="0 0.0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <mass value="3.3"/>
      <inertia ixx="0.06874999999999999" ixy="0" ixz="0" iyy="0.06874999999999999" iyz="0" izz="0.06874999999999999"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.5"/></geometry>
    </collision>
  </link>
  <joint name="elbow" type="continuous">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0 0 -0.5" rpy="0 0.0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.015"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.3"/></geometry>
    </collision>
  </link>
  <joint name="wrist_left" type="continuous">
    <parent link="forearm"/>
    <child link="left_top"/>
    <origin xyz="0 0 -0.3" rpy="0 0.959931 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <link name="left_top">
    <inertial>
      <origin xyz="0 0 -0.075" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0014999999999999998" ixy="0" ixz="0" iyy="0.0014999999999999998" iyz="0" izz="0.0014999999999999998"/>
    </inertial>
  </link>
  <joint name="left_weld" type="fixed">
    <parent link="left_top"/>
    <child link="left_bottom"/>
    <origin xyz="0 0 -0.15" rpy="0 -1.570796 0"/>
  </joint>
  <link name="left_bottom">
    <inertial>
      <origin xyz="0 0 -0.075" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0014999999999999998" ixy="0" ixz="0" iyy="0.0014999999999999998" iyz="0" izz="0.0014999999999999998"/>
    </inertial>
  </link>
  <joint name="wrist_right" type="continuous">
    <parent link="forearm"/>
    <child link="right_top"/>
    <origin xyz="0 0 -0.3" rpy="0 -0.959931 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <link name="right_top">
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.003333333333333334" ixy="0" ixz="0" iyy="0.003333333333333334" iyz="0" izz="0.003333333333333334"/>
    </inertial>
  </link>
  <joint name="finger_right" type="continuous">
    <parent link="right_top"/>
    <child link="right_bottom"/>
    <origin xyz="0 0 -0.2" rpy="0 1.570796 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <link name="right_bottom">
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="0.025"/>
      <inertia ixx="2.083333333333334e-05" ixy="0" ixz="0" iyy="2.083333333333334e-05" iyz="0" izz="2.083333333333334e-05"/>
    </inertial>
  </link>
  <joint name="ball" type="planar">
    <parent link="world"/>
    <child link="ball"/>
    <origin xyz="0 0 0" rpy="0 0.0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="ball">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.007200000000000002" ixy="0" ixz="0" iyy="0.007200000000000002" iyz="0" izz="0.007200000000000002"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
    </collision>
  </link>
</robot>
