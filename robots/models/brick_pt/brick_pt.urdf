<?xml version="1.0"?>
<!-- Point brick of ../shared/reference/benchmarks.md (brick_pt): q = (x, z), m = 1, a point mass.
     Planar convention: the model lives in the x-z plane; revolute axes are "0 -1 0" so that
     positive angles are counter-clockwise with x forward and z up. -->
<robot name="brick_pt">
  <link name="world">
  </link>
  <joint name="x" type="prismatic">
    <parent link="world"/>
    <child link="slider"/>
    <origin xyz="0 0 0" rpy="0 0.0 0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <link name="slider">
  </link>
  <joint name="z" type="prismatic">
    <parent link="slider"/>
    <child link="brick"/>
    <origin xyz="0 0 0" rpy="0 0.0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="brick">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0" ixy="0" ixz="0" iyy="0.0" iyz="0" izz="0.0"/>
    </inertial>
  </link>
</robot>
