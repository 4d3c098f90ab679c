<?xml version="1.0"?>
<!-- Franka Emika Panda written by mtpbench from published facts (see docs/physics.md):
     joint origins from Franka's modified-DH table (a_{i-1}, d_i, alpha_{i-1}) as
     origin xyz = (a, -sin(alpha) d, cos(alpha) d), rpy = (alpha, 0, 0), axis z;
     limits from Franka's datasheet; masses from the published identification (Gaz et al. 2019);
     centres of mass and diagonal inertias are approximations of the link volumes.
     Geometry: primitives only (visual = collision), white links, dark joint caps, grey hand. -->
<robot name="panda">
  <material name="white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="dark"><color rgba="0.18 0.18 0.2 1"/></material>
  <material name="grey"><color rgba="0.55 0.55 0.58 1"/></material>

  <link name="panda_link0">
    <visual><origin xyz="-0.02 0 0.07"/><geometry><cylinder radius="0.07" length="0.14"/></geometry><material name="white"/></visual>
    <collision><origin xyz="-0.02 0 0.07"/><geometry><cylinder radius="0.07" length="0.14"/></geometry></collision>
  </link>

  <joint name="panda_joint1" type="revolute">
    <origin xyz="0 0 0.333" rpy="0 0 0"/><parent link="panda_link0"/><child link="panda_link1"/>
    <axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <link name="panda_link1">
    <inertial><origin xyz="0 0 -0.12"/><mass value="4.970684"/><inertia ixx="0.03" iyy="0.03" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.13"/><geometry><cylinder radius="0.06" length="0.22"/></geometry><material name="white"/></visual>
    <visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.06" length="0.12"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 -0.13"/><geometry><cylinder radius="0.06" length="0.22"/></geometry></collision>
    <collision><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.06" length="0.12"/></geometry></collision>
  </link>

  <joint name="panda_joint2" type="revolute">
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/><parent link="panda_link1"/><child link="panda_link2"/>
    <axis xyz="0 0 1"/><limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175"/>
  </joint>
  <link name="panda_link2">
    <inertial><origin xyz="0 -0.1 0"/><mass value="0.646926"/><inertia ixx="0.003" iyy="0.001" izz="0.003" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 -0.12 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.06" length="0.16"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 -0.12 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.06" length="0.16"/></geometry></collision>
  </link>

  <joint name="panda_joint3" type="revolute">
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/><parent link="panda_link2"/><child link="panda_link3"/>
    <axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <link name="panda_link3">
    <inertial><origin xyz="0.04 0 -0.07"/><mass value="3.228604"/><inertia ixx="0.02" iyy="0.02" izz="0.008" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.1"/><geometry><cylinder radius="0.06" length="0.16"/></geometry><material name="white"/></visual>
    <visual><origin xyz="0.04 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.05" length="0.08"/></geometry><material name="white"/></visual>
    <visual><origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.055" length="0.12"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 -0.1"/><geometry><cylinder radius="0.06" length="0.16"/></geometry></collision>
    <collision><origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.055" length="0.12"/></geometry></collision>
  </link>

  <joint name="panda_joint4" type="revolute">
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/><parent link="panda_link3"/><child link="panda_link4"/>
    <axis xyz="0 0 1"/><limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175"/>
  </joint>
  <link name="panda_link4">
    <inertial><origin xyz="-0.04 0.07 0"/><mass value="3.587895"/><inertia ixx="0.02" iyy="0.008" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0.07 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.055" length="0.1"/></geometry><material name="white"/></visual>
    <visual><origin xyz="-0.04 0.12 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.05" length="0.09"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0.07 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.055" length="0.1"/></geometry></collision>
  </link>

  <joint name="panda_joint5" type="revolute">
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/><parent link="panda_link4"/><child link="panda_link5"/>
    <axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <link name="panda_link5">
    <inertial><origin xyz="0 0 -0.15"/><mass value="1.225946"/><inertia ixx="0.01" iyy="0.01" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.15"/><geometry><cylinder radius="0.055" length="0.24"/></geometry><material name="white"/></visual>
    <visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.055" length="0.12"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 -0.15"/><geometry><cylinder radius="0.055" length="0.24"/></geometry></collision>
    <collision><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.055" length="0.12"/></geometry></collision>
  </link>

  <joint name="panda_joint6" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><parent link="panda_link5"/><child link="panda_link6"/>
    <axis xyz="0 0 1"/><limit lower="-0.0175" upper="3.7525" effort="12" velocity="2.61"/>
  </joint>
  <link name="panda_link6">
    <inertial><origin xyz="0.05 0 0"/><mass value="1.666555"/><inertia ixx="0.002" iyy="0.004" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.044 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.05" length="0.088"/></geometry><material name="white"/></visual>
    <visual><origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.1"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.044 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.05" length="0.088"/></geometry></collision>
    <collision><origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.1"/></geometry></collision>
  </link>

  <joint name="panda_joint7" type="revolute">
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/><parent link="panda_link6"/><child link="panda_link7"/>
    <axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <link name="panda_link7">
    <inertial><origin xyz="0 0 0.06"/><mass value="0.735522"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.06"/><geometry><cylinder radius="0.045" length="0.07"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0 0.06"/><geometry><cylinder radius="0.045" length="0.07"/></geometry></collision>
  </link>

  <joint name="panda_joint8" type="fixed">
    <origin xyz="0 0 0.107" rpy="0 0 0"/><parent link="panda_link7"/><child link="panda_link8"/>
  </joint>
  <link name="panda_link8"/>

  <joint name="panda_hand_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 -0.7853981633974483"/><parent link="panda_link8"/><child link="panda_hand"/>
  </joint>
  <link name="panda_hand">
    <inertial><origin xyz="0 0 0.03"/><mass value="0.73"/><inertia ixx="0.0026" iyy="0.0003" izz="0.0026" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.005"/><geometry><cylinder radius="0.04" length="0.01"/></geometry><material name="dark"/></visual>
    <visual><origin xyz="0 0 0.032"/><geometry><box size="0.05 0.2 0.045"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.032"/><geometry><box size="0.05 0.2 0.045"/></geometry></collision>
  </link>

  <joint name="panda_finger_joint1" type="prismatic">
    <origin xyz="0 0 0.0584" rpy="0 0 0"/><parent link="panda_hand"/><child link="panda_leftfinger"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="100" velocity="0.2"/>
  </joint>
  <link name="panda_leftfinger">
    <inertial><origin xyz="0 0.0075 0.027"/><mass value="0.015"/><inertia ixx="3e-6" iyy="3e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0.0075 0.027"/><geometry><box size="0.02 0.015 0.05"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0.0075 0.027"/><geometry><box size="0.02 0.015 0.05"/></geometry></collision>
  </link>

  <joint name="panda_finger_joint2" type="prismatic">
    <origin xyz="0 0 0.0584" rpy="0 0 0"/><parent link="panda_hand"/><child link="panda_rightfinger"/>
    <axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="100" velocity="0.2"/>
    <mimic joint="panda_finger_joint1"/>
  </joint>
  <link name="panda_rightfinger">
    <inertial><origin xyz="0 -0.0075 0.027"/><mass value="0.015"/><inertia ixx="3e-6" iyy="3e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 -0.0075 0.027"/><geometry><box size="0.02 0.015 0.05"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 -0.0075 0.027"/><geometry><box size="0.02 0.015 0.05"/></geometry></collision>
  </link>

  <joint name="panda_hand_tcp_joint" type="fixed">
    <origin xyz="0 0 0.1034" rpy="0 0 0"/><parent link="panda_hand"/><child link="panda_hand_tcp"/>
  </joint>
  <link name="panda_hand_tcp"/>
</robot>
