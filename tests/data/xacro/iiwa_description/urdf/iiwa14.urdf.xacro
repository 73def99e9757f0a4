<?xml version="1.0"?>
<!-- The iiwa 14 of tests/data/iiwa14.urdf written as xacro: an include through $(find iiwa_description), a macro per link, a property. Loaded with package_dirs=[tests/data/xacro] it is the same robot. -->
<robot name="iiwa14" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(find iiwa_description)/urdf/iiwa_link.xacro"/>
  <xacro:property name="tool_offset" value="0 0 0.126"/>
  <link name="iiwa_link_0"/>
  <xacro:iiwa_link index="1" parent="iiwa_link_0" xyz="0 0 0" rpy="0 0 0" lower="-2.9670597283903604" upper="2.9670597283903604" mass="4.0"/>
  <xacro:iiwa_link index="2" parent="iiwa_link_1" xyz="0 0 0.35999999999999999" rpy="-1.5707963267948966 0 0" lower="-2.0943951023931953" upper="2.0943951023931953" mass="4.0"/>
  <xacro:iiwa_link index="3" parent="iiwa_link_2" xyz="0 0 0" rpy="1.5707963267948966 0 0" lower="-2.9670597283903604" upper="2.9670597283903604" mass="3.0"/>
  <xacro:iiwa_link index="4" parent="iiwa_link_3" xyz="0 0 0.41999999999999998" rpy="1.5707963267948966 0 0" lower="-2.0943951023931953" upper="2.0943951023931953" mass="2.7"/>
  <xacro:iiwa_link index="5" parent="iiwa_link_4" xyz="0 0 0" rpy="-1.5707963267948966 0 0" lower="-2.9670597283903604" upper="2.9670597283903604" mass="1.7"/>
  <xacro:iiwa_link index="6" parent="iiwa_link_5" xyz="0 0 0.40000000000000002" rpy="-1.5707963267948966 0 0" lower="-2.0943951023931953" upper="2.0943951023931953" mass="1.8"/>
  <xacro:iiwa_link index="7" parent="iiwa_link_6" xyz="0 0 0" rpy="1.5707963267948966 0 0" lower="-3.0543261909900767" upper="3.0543261909900767" mass="0.3"/>
  <link name="tool0"/>
  <joint name="iiwa_joint_tool0" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="tool0"/>
    <origin xyz="${tool_offset}" rpy="0 0 0"/>
  </joint>
</robot>
