<?xml version="1.0"?>
<!-- Rigid block of ../shared/reference/benchmarks.md (brick_blk): m = 1, 0.4 x 0.2, I = m (w^2 + h^2) / 12.
     Planar convention: the model lives in the x-z plane; revolute axes are "0 -1 0" so that
     positive angles are counter-clockwise with x forward and z up. -->
<robot name="brick">
  <link name="brick">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01666666666666667" ixy="0" ixz="0" iyy="0.01666666666666667" iyz="0" izz="0.01666666666666667"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.4 0.1 0.2"/></geometry>
    </collision>
  </link>
</robot>
