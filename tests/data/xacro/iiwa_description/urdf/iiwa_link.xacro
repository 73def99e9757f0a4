<?xml version="1.0"?>
<!-- One link and the revolute joint that moves it (test data of the xacro loader). -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="iiwa_link" params="index parent xyz rpy lower upper mass">
    <link name="iiwa_link_${index}">
      <inertial>
        <origin xyz="0 0 0" rpy="0 0 0"/>
        <mass value="${mass}"/>
        <inertia ixx="${0.01 * mass}" iyy="${0.01 * mass}" izz="${0.005 * mass}" ixy="0" ixz="0" iyz="0"/>
      </inertial>
    </link>
    <joint name="iiwa_joint_${index}" type="revolute">
      <parent link="${parent}"/>
      <child link="iiwa_link_${index}"/>
      <origin xyz="${xyz}" rpy="${rpy}"/>
      <axis xyz="0 0 1"/>
      <limit lower="${lower}" upper="${upper}" effort="300" velocity="1.5"/>
    </joint>
  </xacro:macro>
</robot>
