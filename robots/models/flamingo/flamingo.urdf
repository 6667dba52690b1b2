<?xml version="1.0"?>
<!-- Spring Flamingo (paper section 4.3), IHMC's own parameters (../shared/reference/models.md): torso 12 kg,
     COM 0.20 above the hip axis, I 0.10; thigh and shank 0.42 long; ankle to toe 0.1725, to heel 0.0575,
     soles 0.04 below the ankle. Our choices: foot COM mid-sole (0.0575, -0.02); hip range +-1.5, ankle +-1.0.
     Planar convention: the model lives in the x-z plane; revolute axes are "0 -1 0" so that
     positive angles are counter-clockwise with x forward and z up. -->
<robot name="flamingo">
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
  </link>
  <joint name="left_hip" type="revolute">
    <parent link="torso"/>
    <child link="left_thigh"/>
    <origin xyz="0 0 0" rpy="0 0.0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.5" upper="1.5" effort="40" velocity="10"/>
  </joint>
  <link name="left_thigh">
    <inertial>
      <origin xyz="0 0 -0.3029" rpy="0 0 0"/>
      <mass value="0.4598"/>
      <inertia ixx="0.01256" ixy="0" ixz="0" iyy="0.01256" iyz="0" izz="0.01256"/>
    </inertial>
  </link>
  <joint name="left_knee" type="revolute">
    <parent link="left_thigh"/>
    <child link="left_shank"/>
    <origin xyz="0 0 -0.42" rpy="0 0.0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141593" upper="0.0" effort="40" velocity="10"/>
  </joint>
  <link name="left_shank">
    <inertial>
      <origin xyz="0 0 -0.1818" rpy="0 0 0"/>
      <mass value="0.306"/>
      <inertia ixx="0.00952" ixy="0" ixz="0" iyy="0.00952" iyz="0" izz="0.00952"/>
    </inertial>
  </link>
  <joint name="left_ankle" type="revolute">
    <parent link="left_shank"/>
    <child link="left_foot"/>
    <origin xyz="0 0 -0.42" rpy="0 0.0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.0" upper="1.0" effort="20" velocity="10"/>
  </joint>
  <link name="left_foot">
    <inertial>
      <origin xyz="0.0575 0 -0.02" rpy="0 0 0"/>
      <mass value="0.3466"/>
      <inertia ixx="0.0015" ixy="0" ixz="0" iyy="0.0015" iyz="0" izz="0.0015"/>
    </inertial>
    <collision>
      <origin xyz="0.0575 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.23 0.05 0.04"/></geometry>
    </collision>
  </link>
  <joint name="right_hip" type="revolute">
    <parent link="torso"/>
    <child link="right_thigh"/>
    <origin xyz="0 0 0" rpy="0 0.0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.5" upper="1.5" effort="40" velocity="10"/>
  </joint>
  <link name="right_thigh">
    <inertial>
      <origin xyz="0 0 -0.3029" rpy="0 0 0"/>
      <mass value="0.4598"/>
      <inertia ixx="0.01256" ixy="0" ixz="0" iyy="0.01256" iyz="0" izz="0.01256"/>
    </inertial>
  </link>
  <joint name="right_knee" type="revolute">
    <parent link="right_thigh"/>
    <child link="right_shank"/>
    <origin xyz="0 0 -0.42" rpy="0 0.0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141593" upper="0.0" effort="40" velocity="10"/>
  </joint>
  <link name="right_shank">
    <inertial>
      <origin xyz="0 0 -0.1818" rpy="0 0 0"/>
      <mass value="0.306"/>
      <inertia ixx="0.00952" ixy="0" ixz="0" iyy="0.00952" iyz="0" izz="0.00952"/>
    </inertial>
  </link>
  <joint name="right_ankle" type="revolute">
    <parent link="right_shank"/>
    <child link="right_foot"/>
    <origin xyz="0 0 -0.42" rpy="0 0.0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.0" upper="1.0" effort="20" velocity="10"/>
  </joint>
  <link name="right_foot">
    <inertial>
      <origin xyz="0.0575 0 -0.02" rpy="0 0 0"/>
      <mass value="0.3466"/>
      <inertia ixx="0.0015" ixy="0" ixz="0" iyy="0.0015" iyz="0" izz="0.0015"/>
    </inertial>
    <collision>
      <origin xyz="0.0575 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.23 0.05 0.04"/></geometry>
    </collision>
  </link>
</robot>
