<?xml version="1.0"?>
<!-- A hand-written test robot for the URDF import: a biped with point-sphere feet, a floating base
     below a "world" link, rotated joint frames, continuous knees, ankles (locked at 10 deg in the
     problem), and an arm that abducts out of the sagittal plane with a hand that mimics it. -->
<robot name="kangaroo">
  <link name="world"/>
  <joint name="float" type="floating">
    <parent link="world"/>
    <child link="pelvis"/>
  </joint>
  <link name="pelvis">
    <inertial>
      <origin xyz="0.01 0 0.08" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.02" ixy="0.001" ixz="0.002" iyy="0.025" iyz="0.0" izz="0.015"/>
    </inertial>
  </link>

  <!-- left leg: the hip frame is turned half a turn about z, so its -y axis is the world's +y -->
  <joint name="hip_l" type="revolute">
    <parent link="pelvis"/>
    <child link="thigh_l"/>
    <origin xyz="0 0.08 0" rpy="0 0 3.141592653589793"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.0" upper="1.5" effort="50" velocity="20"/>
  </joint>
  <link name="thigh_l">
    <inertial>
      <origin xyz="0 0 -0.15" rpy="0.1 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.006" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.0004"/>
    </inertial>
  </link>
  <joint name="knee_l" type="continuous">
    <parent link="thigh_l"/>
    <child link="shank_l"/>
    <origin xyz="0 0 -0.3" rpy="0 0 3.141592653589793"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="shank_l">
    <inertial>
      <origin xyz="0 0 -0.15"/>
      <mass value="0.5"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.0002"/>
    </inertial>
  </link>
  <joint name="ankle_l" type="revolute">
    <parent link="shank_l"/>
    <child link="foot_l"/>
    <origin xyz="0 0 -0.3"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.8" upper="0.8" effort="20" velocity="20"/>
  </joint>
  <link name="foot_l">
    <inertial>
      <origin xyz="0.03 0 -0.02"/>
      <mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0003"/>
    </inertial>
    <collision>
      <origin xyz="-0.03 0 -0.03"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.09 0 -0.03"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>

  <!-- right leg: frames not turned -->
  <joint name="hip_r" type="revolute">
    <parent link="pelvis"/>
    <child link="thigh_r"/>
    <origin xyz="0 -0.08 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.0" effort="50" velocity="20"/>
  </joint>
  <link name="thigh_r">
    <inertial>
      <origin xyz="0 0 -0.15" rpy="0.1 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.006" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.0004"/>
    </inertial>
  </link>
  <joint name="knee_r" type="continuous">
    <parent link="thigh_r"/>
    <child link="shank_r"/>
    <origin xyz="0 0 -0.3"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="shank_r">
    <inertial>
      <origin xyz="0 0 -0.15"/>
      <mass value="0.5"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.0002"/>
    </inertial>
  </link>
  <joint name="ankle_r" type="revolute">
    <parent link="shank_r"/>
    <child link="foot_r"/>
    <origin xyz="0 0 -0.3"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.8" upper="0.8" effort="20" velocity="20"/>
  </joint>
  <link name="foot_r">
    <inertial>
      <origin xyz="0.03 0 -0.02"/>
      <mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0003"/>
    </inertial>
    <collision>
      <origin xyz="-0.03 0 -0.03"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.09 0 -0.03"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>

  <!-- an arm abducting about x (out of the sagittal plane) and a hand that mimics it -->
  <joint name="shoulder" type="revolute">
    <parent link="pelvis"/>
    <child link="arm"/>
    <origin xyz="0 0.12 0.2"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="1.5" effort="10" velocity="10"/>
  </joint>
  <link name="arm">
    <inertial>
      <origin xyz="0 0.0 -0.1"/>
      <mass value="0.3"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <joint name="wrist" type="revolute">
    <parent link="arm"/>
    <child link="hand"/>
    <origin xyz="0 0 -0.2"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="10"/>
    <mimic joint="shoulder" multiplier="0.5" offset="0.1"/>
  </joint>
  <link name="hand">
    <inertial>
      <origin xyz="0 0 -0.03"/>
      <mass value="0.1"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
</robot>
