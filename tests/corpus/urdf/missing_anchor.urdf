<?xml version="1.0"?>
<robot name="five_anchors">
  <link name="payload">
    <inertial>
      <origin xyz="0 0 0.1"/>
      <mass value="10"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
  </link>
  <link name="payload_anchor_0"/>
  <joint name="j0" type="fixed"><parent link="payload"/><child link="payload_anchor_0"/><origin xyz="0.1 0 0.15"/></joint>
</robot>
