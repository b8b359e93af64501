<?xml version="1.0"?>
<!--
  Cobuild's drywall robot: a KR 120-class six-axis industrial arm (120 kg payload
  class; a 25-30 kg gypsum board plus a vacuum gripper is well inside it) on a
  6.5 m floor track, with a vacuum end effector.

  Written for Cobuild from published KR 120-class dimensions, in the ROS
  conventions: metres, radians, z up, x forward. Joint 0 is the track (prismatic
  along the rail); a1..a6 are the arm's axes. At zero the upper arm stands
  vertical and the forearm points forward along x. `tool0` is the tool frame:
  its origin is the centre of the suction face, its z axis points out of the
  gripper (the direction it pushes). Geometry is simple shapes only.

  Velocity limits are the arm's rated axis speeds; accelerations are not part
  of URDF and come from cobuild_robot's PlanSettings.
-->
<robot name="cobuild_kr120_track">
  <material name="rail_grey"><color rgba="0.35 0.36 0.38 1"/></material>
  <material name="kuka_orange"><color rgba="1.0 0.40 0.0 1"/></material>
  <material name="dark"><color rgba="0.12 0.12 0.13 1"/></material>
  <material name="suction_blue"><color rgba="0.15 0.35 0.80 1"/></material>

  <link name="track_rail">
    <inertial>
      <origin xyz="3.25 0 0.06"/>
      <mass value="900"/>
      <inertia ixx="19" ixy="0" ixz="0" iyy="3170" iyz="0" izz="3180"/>
    </inertial>
    <visual>
      <origin xyz="3.25 0 0.06"/>
      <geometry><box size="7.4 0.5 0.12"/></geometry>
      <material name="rail_grey"/>
    </visual>
    <collision>
      <origin xyz="3.25 0 0.06"/>
      <geometry><box size="7.4 0.5 0.12"/></geometry>
    </collision>
  </link>

  <joint name="track" type="prismatic">
    <parent link="track_rail"/>
    <child link="carriage"/>
    <origin xyz="0 0 0.12"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="6.5" velocity="1.0" effort="8000"/>
  </joint>

  <link name="carriage">
    <inertial>
      <origin xyz="0 0 0.075"/>
      <mass value="350"/>
      <inertia ixx="24" ixy="0" ixz="0" iyy="24" iyz="0" izz="47"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.075"/>
      <geometry><box size="0.9 0.9 0.15"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.075"/>
      <geometry><box size="0.9 0.9 0.15"/></geometry>
    </collision>
  </link>

  <joint name="a1" type="revolute">
    <parent link="carriage"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.15"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.22" upper="3.22" velocity="2.37" effort="12000"/>
  </joint>

  <link name="link_1">
    <inertial>
      <origin xyz="0.1 0 0.3"/>
      <mass value="380"/>
      <inertia ixx="30" ixy="0" ixz="0" iyy="32" iyz="0" izz="24"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.25"/>
      <geometry><cylinder radius="0.36" length="0.5"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <visual>
      <origin xyz="0.24 0 0.6"/>
      <geometry><box size="0.34 0.46 0.3"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.25"/>
      <geometry><cylinder radius="0.36" length="0.5"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.24 0 0.6"/>
      <geometry><box size="0.34 0.46 0.3"/></geometry>
    </collision>
  </link>

  <joint name="a2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0.32 0 0.6"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.9" upper="1.55" velocity="2.0" effort="12000"/>
  </joint>

  <link name="link_2">
    <inertial>
      <origin xyz="0 0 0.5"/>
      <mass value="220"/>
      <inertia ixx="20" ixy="0" ixz="0" iyy="20" iyz="0" izz="3"/>
    </inertial>
    <visual>
      <origin xyz="0 0.28 0.5"/>
      <geometry><box size="0.26 0.18 1.2"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0.28 0.5"/>
      <geometry><box size="0.26 0.18 1.2"/></geometry>
    </collision>
  </link>

  <joint name="a3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 1.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="2.4" velocity="2.1" effort="6000"/>
  </joint>

  <link name="link_3">
    <inertial>
      <origin xyz="0.15 0 0.04"/>
      <mass value="120"/>
      <inertia ixx="3" ixy="0" ixz="0" iyy="6" iyz="0" izz="6"/>
    </inertial>
    <visual>
      <origin xyz="0.1 0 0.04"/>
      <geometry><box size="0.5 0.34 0.34"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0.1 0 0.04"/>
      <geometry><box size="0.5 0.34 0.34"/></geometry>
    </collision>
  </link>

  <joint name="a4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0.35 0 0.04"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.1" upper="6.1" velocity="5.1" effort="1500"/>
  </joint>

  <link name="link_4">
    <inertial>
      <origin xyz="0.3 0 0"/>
      <mass value="60"/>
      <inertia ixx="0.4" ixy="0" ixz="0" iyy="2" iyz="0" izz="2"/>
    </inertial>
    <visual>
      <origin xyz="0.32 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.11" length="0.56"/></geometry>
      <material name="kuka_orange"/>
    </visual>
    <collision>
      <origin xyz="0.32 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.11" length="0.56"/></geometry>
    </collision>
  </link>

  <joint name="a5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0.65 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.18" upper="2.18" velocity="4.5" effort="1200"/>
  </joint>

  <link name="link_5">
    <inertial>
      <origin xyz="0.06 0 0"/>
      <mass value="25"/>
      <inertia ixx="0.15" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.2"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.2"/></geometry>
    </collision>
  </link>

  <joint name="a6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0.2 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.1" upper="6.1" velocity="5.0" effort="800"/>
  </joint>

  <link name="link_6">
    <inertial>
      <origin xyz="-0.02 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
    <visual>
      <origin xyz="-0.02 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.08" length="0.04"/></geometry>
      <material name="dark"/>
    </visual>
  </link>

  <joint name="gripper_mount" type="fixed">
    <parent link="link_6"/>
    <child link="vacuum_gripper"/>
    <origin xyz="0 0 0"/>
  </joint>

  <!-- A vacuum frame: a stem off the flange and a 0.5 m x 0.8 m plate with four cups. -->
  <link name="vacuum_gripper">
    <inertial>
      <origin xyz="0.12 0 0"/>
      <mass value="18"/>
      <inertia ixx="1.3" ixy="0" ixz="0" iyy="1" iyz="0" izz="0.4"/>
    </inertial>
    <visual>
      <origin xyz="0.075 0 0"/>
      <geometry><box size="0.15 0.12 0.12"/></geometry>
      <material name="dark"/>
    </visual>
    <visual>
      <origin xyz="0.17 0 0"/>
      <geometry><box size="0.04 0.5 0.8"/></geometry>
      <material name="rail_grey"/>
    </visual>
    <visual>
      <origin xyz="0.2 0.18 0.32" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.02"/></geometry>
      <material name="suction_blue"/>
    </visual>
    <visual>
      <origin xyz="0.2 -0.18 0.32" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.02"/></geometry>
      <material name="suction_blue"/>
    </visual>
    <visual>
      <origin xyz="0.2 0.18 -0.32" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.02"/></geometry>
      <material name="suction_blue"/>
    </visual>
    <visual>
      <origin xyz="0.2 -0.18 -0.32" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.02"/></geometry>
      <material name="suction_blue"/>
    </visual>
    <collision>
      <origin xyz="0.1 0 0"/>
      <geometry><box size="0.2 0.5 0.8"/></geometry>
    </collision>
  </link>

  <joint name="tcp" type="fixed">
    <parent link="vacuum_gripper"/>
    <child link="tool0"/>
    <origin xyz="0.21 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>

  <link name="tool0"/>
</robot>
