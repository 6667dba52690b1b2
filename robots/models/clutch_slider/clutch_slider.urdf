<?xml version="1.0"?>
<!-- A cart of 1 kg on a horizontal rail (q = x), for the clutch of paper eqs. 41-42. -->
<robot name="clutch_slider">
  <link name="world">
  </link>
  <joint name="x" type="prismatic">
    <parent link="world"/>
    <child link="cart"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <link name="cart">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0" ixy="0" ixz="0" iyy="0.0" iyz="0" izz="0.0"/>
    </inertial>
  </link>
</robot>
