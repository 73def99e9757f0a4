<?xml version="1.0"?>
<!-- KUKA LBR iiwa 14 R820 built from its standard DH table (tests/data/iiwa14-dh.csv: d1 = 0.36, d3 = 0.42, d5 = 0.40, d7 = 0.126 m, alternating +-90 degree twists; joint limits from the KUKA data sheet). Each joint origin is the DH link transform of the previous row; link masses 4, 4, 3, 2.7, 1.7, 1.8, 0.3 kg (rough values, as in the ROS iiwa_stack description) with small centred inertias; no meshes. -->
<robot name="iiwa14">
  <link name="iiwa_link_0"/>
  <link name="iiwa_link_1">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="4.0"/><inertia ixx="0.04" iyy="0.04" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/><child link="iiwa_link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="300" velocity="1.5"/>
  </joint>
  <link name="iiwa_link_2">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="4.0"/><inertia ixx="0.04" iyy="0.04" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/><child link="iiwa_link_2"/>
    <origin xyz="0 0 0.35999999999999999" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="300" velocity="1.5"/>
  </joint>
  <link name="iiwa_link_3">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="3.0"/><inertia ixx="0.03" iyy="0.03" izz="0.015" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/><child link="iiwa_link_3"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="300" velocity="1.5"/>
  </joint>
  <link name="iiwa_link_4">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="2.7"/><inertia ixx="0.027" iyy="0.027" izz="0.0135" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/><child link="iiwa_link_4"/>
    <origin xyz="0 0 0.41999999999999998" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="300" velocity="1.5"/>
  </joint>
  <link name="iiwa_link_5">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1.7"/><inertia ixx="0.017" iyy="0.017" izz="0.0085" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/><child link="iiwa_link_5"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="300" velocity="1.5"/>
  </joint>
  <link name="iiwa_link_6">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1.8"/><inertia ixx="0.018" iyy="0.018" izz="0.009" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/><child link="iiwa_link_6"/>
    <origin xyz="0 0 0.40000000000000002" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="300" velocity="1.5"/>
  </joint>
  <link name="iiwa_link_7">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.3"/><inertia ixx="0.003" iyy="0.003" izz="0.0015" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/><child link="iiwa_link_7"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0543261909900767" upper="3.0543261909900767" effort="300" velocity="1.5"/>
  </joint>
  <link name="tool0"/>
  <joint name="iiwa_joint_tool0" type="fixed">
    <parent link="iiwa_link_7"/><child link="tool0"/>
    <origin xyz="0 0 0.126" rpy="0 0 0"/>
  </joint>
</robot>
