<?xml version="1.0"?>
<!-- A free rigid box, 1 kg, 0.2 x 0.1 x 0.05 m (the paper's foot sole), for contact tests. -->
<robot name="box">
  <link name="box">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <!-- solid box: I = m/12 (b^2 + c^2), ... -->
      <inertia ixx="0.00104166666666667" ixy="0" ixz="0" iyy="0.00354166666666667" iyz="0" izz="0.00416666666666667"/>
    </inertial>
    <visual>
      <geometry><box size="0.2 0.1 0.05"/></geometry>
      <material name="box_orange"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
    <collision>
      <geometry><box size="0.2 0.1 0.05"/></geometry>
    </collision>
  </link>
</robot>
