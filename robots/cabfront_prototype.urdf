<?xml version="1.0"?>
<!-- A 6-DoF arm modelled on the scaled Cab Front Cleaning prototype of Moura et al. (2018):
     base yaw, three parallel pitch joints (shoulder, elbow, wrist), wrist yaw and a tool roll,
     sized to wipe a 1/8-scale cab front standing ~0.4 m in front of it. Dynamixel-class
     servos: about 3 rad/s and ±150° (the AX-12's 300° range). Written for cabwipe; kinematics
     only (the inertias are nominal placeholders that cabwipe does not use). -->
<robot name="cabfront_prototype">
  <link name="base_link"/>
  <link name="link1"/>
  <link name="link2"/>
  <link name="link3"/>
  <link name="link4"/>
  <link name="link5"/>
  <link name="link6"/>
  <link name="tool_flange"/>

  <joint name="base_yaw" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" velocity="3.0" effort="1.5"/>
  </joint>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" velocity="3.0" effort="1.5"/>
  </joint>
  <!-- upper arm: 0.22 m along z at zero -->
  <joint name="elbow_pitch" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0 0 0.22" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" velocity="3.0" effort="1.5"/>
  </joint>
  <!-- forearm: 0.20 m along x at zero -->
  <joint name="wrist_pitch" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0.20 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" velocity="3.0" effort="1.5"/>
  </joint>
  <joint name="wrist_yaw" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0.04 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" velocity="3.0" effort="1.5"/>
  </joint>
  <joint name="tool_roll" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0.04 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.6" upper="2.6" velocity="3.0" effort="1.5"/>
  </joint>
  <!-- flange: z along the tool axis (link6's x) -->
  <joint name="flange" type="fixed">
    <parent link="link6"/><child link="tool_flange"/>
    <origin xyz="0.02 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
</robot>
