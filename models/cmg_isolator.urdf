<?xml version="1.0"?>
<!-- A CMG on a cubic hexapod isolator, mounted on a spacecraft bus.
     Frames: the root link "bus" defines the base frame (z up toward the payload). The payload
     frame coincides with the base frame at rest (floating joint with identity origin), so every
     coordinate below is a base-frame coordinate at equilibrium [m, kg, kg·m²].
     Anchors: struts along the edges of a 0.25 m cube centred at z = 0.10 m, cut at z = 0.02 m
     (base) and z = 0.17 m (payload), from the cubic_anchors example of mvis-hexapod
     with arguments 0.25 0.10 0.02 0.17.
     Strut i joins base_anchor_i to payload_anchor_i. -->
<robot name="cmg_isolator">
  <link name="bus">
    <inertial>
      <origin xyz="0 0 -0.6" rpy="0 0 0"/>
      <mass value="600.0"/>
      <inertia ixx="180.0" ixy="2.0" ixz="-1.5" iyy="210.0" iyz="1.0" izz="150.0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.6 0.6 0.04"/></geometry>
    </visual>
  </link>
  <link name="payload">
    <!-- CMG assembly: rotor, gimbal and housing. COM at the cube centre (slightly off axis). -->
    <inertial>
      <origin xyz="0.002 -0.001 0.10" rpy="0 0 0"/>
      <mass value="24.0"/>
      <inertia ixx="0.42" ixy="0.008" ixz="-0.004" iyy="0.45" iyz="0.006" izz="0.36"/>
    </inertial>
    <!-- Visuals: the top plate that carries the payload anchors (z = 0.17 m) and the CMG
         housing hanging from it inside the hexapod, clear of the base anchors (z = 0.02 m). -->
    <visual>
      <origin xyz="0 0 0.1775" rpy="0 0 0"/>
      <geometry><box size="0.44 0.44 0.015"/></geometry>
    </visual>
    <visual>
      <origin xyz="0 0 0.105" rpy="0 0 0"/>
      <geometry><box size="0.24 0.24 0.13"/></geometry>
    </visual>
  </link>
  <joint name="isolator" type="floating">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="bus"/>
    <child link="payload"/>
  </joint>
  <link name="base_anchor_0"/>
  <joint name="base_anchor_0_joint" type="fixed">
    <origin xyz="-0.045000 0.205000 0.020000" rpy="0 0 0"/>
    <parent link="bus"/>
    <child link="base_anchor_0"/>
  </joint>
  <link name="base_anchor_1"/>
  <joint name="base_anchor_1_joint" type="fixed">
    <origin xyz="-0.063529 0.200035 0.020000" rpy="0 0 0"/>
    <parent link="bus"/>
    <child link="base_anchor_1"/>
  </joint>
  <link name="base_anchor_2"/>
  <joint name="base_anchor_2_joint" type="fixed">
    <origin xyz="-0.155035 -0.141471 0.020000" rpy="0 0 0"/>
    <parent link="bus"/>
    <child link="base_anchor_2"/>
  </joint>
  <link name="base_anchor_3"/>
  <joint name="base_anchor_3_joint" type="fixed">
    <origin xyz="-0.141471 -0.155035 0.020000" rpy="0 0 0"/>
    <parent link="bus"/>
    <child link="base_anchor_3"/>
  </joint>
  <link name="base_anchor_4"/>
  <joint name="base_anchor_4_joint" type="fixed">
    <origin xyz="0.200035 -0.063529 0.020000" rpy="0 0 0"/>
    <parent link="bus"/>
    <child link="base_anchor_4"/>
  </joint>
  <link name="base_anchor_5"/>
  <joint name="base_anchor_5_joint" type="fixed">
    <origin xyz="0.205000 -0.045000 0.020000" rpy="0 0 0"/>
    <parent link="bus"/>
    <child link="base_anchor_5"/>
  </joint>
  <link name="payload_anchor_0"/>
  <joint name="payload_anchor_0_joint" type="fixed">
    <origin xyz="-0.195000 0.055000 0.170000" rpy="0 0 0"/>
    <parent link="payload"/>
    <child link="payload_anchor_0"/>
  </joint>
  <link name="payload_anchor_1"/>
  <joint name="payload_anchor_1_joint" type="fixed">
    <origin xyz="0.141375 0.145131 0.170000" rpy="0 0 0"/>
    <parent link="payload"/>
    <child link="payload_anchor_1"/>
  </joint>
  <link name="payload_anchor_2"/>
  <joint name="payload_anchor_2_joint" type="fixed">
    <origin xyz="0.049869 -0.196375 0.170000" rpy="0 0 0"/>
    <parent link="payload"/>
    <child link="payload_anchor_2"/>
  </joint>
  <link name="payload_anchor_3"/>
  <joint name="payload_anchor_3_joint" type="fixed">
    <origin xyz="-0.196375 0.049869 0.170000" rpy="0 0 0"/>
    <parent link="payload"/>
    <child link="payload_anchor_3"/>
  </joint>
  <link name="payload_anchor_4"/>
  <joint name="payload_anchor_4_joint" type="fixed">
    <origin xyz="0.145131 0.141375 0.170000" rpy="0 0 0"/>
    <parent link="payload"/>
    <child link="payload_anchor_4"/>
  </joint>
  <link name="payload_anchor_5"/>
  <joint name="payload_anchor_5_joint" type="fixed">
    <origin xyz="0.055000 -0.195000 0.170000" rpy="0 0 0"/>
    <parent link="payload"/>
    <child link="payload_anchor_5"/>
  </joint>
</robot>
