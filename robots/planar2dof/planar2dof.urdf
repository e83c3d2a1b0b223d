<?xml version="1.0"?>
<!--
  The lab's planar 2-DOF arm (../shared/reference/robot-control-lab-report-2dof.txt, section 1.1).

  Two revolute joints move the arm in the vertical x-z plane. Both joint axes point along -y, so a
  positive angle lifts the link from the horizontal x axis toward +z (up, against gravity -z):
  q = 0 is the horizontal arm, q1 is measured from the horizontal and q2 relative to link 1.
  Links a1 = a2 = 1 m carry point masses m1 = m2 = 1 kg at their tips (zero rotational inertia);
  there is no friction. Visual geometry only: thin cylinders for the links, spheres for the masses.
-->
<robot name="planar2dof">
  <material name="grey"><color rgba="0.6 0.6 0.65 1.0"/></material>
  <material name="blue"><color rgba="0.15 0.35 0.8 1.0"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.1 1.0"/></material>

  <link name="base_link">
    <visual>
      <geometry><box size="0.15 0.15 0.15"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="500" velocity="20"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="1 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="1.0"/></geometry>
      <material name="blue"/>
    </visual>
    <visual>
      <origin xyz="1 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="orange"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="500" velocity="20"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="1 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="1.0"/></geometry>
      <material name="blue"/>
    </visual>
    <visual>
      <origin xyz="1 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="orange"/>
    </visual>
  </link>

  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
  </joint>

  <link name="tip"/>
</robot>
