<?xml version="1.0"?>
<!-- Franka Emika Panda written by mtpbench from published facts (see docs/physics.md):
     joint origins from Franka's modified-DH table (a_{i-1}, d_i, alpha_{i-1}) as
     origin xyz = (a, -sin(alpha) d, cos(alpha) d), rpy = (alpha, 0, 0), axis z;
     limits from Franka's datasheet; arm masses, centres of mass and inertias from the published
     dynamic identification (Gaz et al. 2019, as in franka_ros); hand and fingers approximated.
     Geometry: collision = primitives; visual = the project's link meshes (meshes/*.obj, made by
     scripts/make_meshes.py in these link frames; colours from their .mtl: white links, dark
     joint caps, grey hand and fingers).
     This variant differs from panda.urdf in the finger colliders only: each finger is the
     Franka Hand's four boxes (screw mount, sledge, diagonal, rubber tip) instead of one box;
     the tip, the pad that touches objects, spans z 0.036-0.0545 m in the finger frame and is
     17.5 mm wide (panda.urdf: one box z 0.002-0.052, 20 mm wide). -->
<robot name="panda">
  <material name="white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="dark"><color rgba="0.18 0.18 0.2 1"/></material>
  <material name="grey"><color rgba="0.55 0.55 0.58 1"/></material>

  <link name="panda_link0">
    <visual><geometry><mesh filename="meshes/panda_link0.obj"/></geometry></visual>
    <collision><origin xyz="-0.02 0 0.07"/><geometry><cylinder radius="0.07" length="0.14"/></geometry></collision>
  </link>

  <joint name="panda_joint1" type="revolute">
    <origin xyz="0 0 0.333" rpy="0 0 0"/><parent link="panda_link0"/><child link="panda_link1"/>
    <axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <link name="panda_link1">
    <inertial><origin xyz="3.875e-03 2.081e-03 -0.04762"/><mass value="4.970684"/><inertia ixx="7.0337e-01" ixy="-1.39e-04" ixz="6.772e-03" iyy="7.0661e-01" iyz="1.9169e-02" izz="9.117e-03"/></inertial>
    <visual><geometry><mesh filename="meshes/panda_link1.obj"/></geometry></visual>
    <collision><origin xyz="0 0 -0.13"/><geometry><cylinder radius="0.06" length="0.22"/></geometry></collision>
    <collision><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.06" length="0.12"/></geometry></collision>
  </link>

  <joint name="panda_joint2" type="revolute">
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/><parent link="panda_link1"/><child link="panda_link2"/>
    <axis xyz="0 0 1"/><limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175"/>
  </joint>
  <link name="panda_link2">
    <inertial><origin xyz="-3.141e-03 -2.872e-02 3.495e-03"/><mass value="0.646926"/><inertia ixx="7.962e-03" ixy="-3.925e-03" ixz="1.0254e-02" iyy="2.811e-02" iyz="7.04e-04" izz="2.5995e-02"/></inertial>
    <visual><geometry><mesh filename="meshes/panda_link2.obj"/></geometry></visual>
    <collision><origin xyz="0 -0.12 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.06" length="0.16"/></geometry></collision>
  </link>

  <joint name="panda_joint3" type="revolute">
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/><parent link="panda_link2"/><child link="panda_link3"/>
    <axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <link name="panda_link3">
    <inertial><origin xyz="2.7518e-02 3.9252e-02 -6.6502e-02"/><mass value="3.228604"/><inertia ixx="3.7242e-02" ixy="-4.761e-03" ixz="-1.1396e-02" iyy="3.6155e-02" iyz="-1.2805e-02" izz="1.083e-02"/></inertial>
    <visual><geometry><mesh filename="meshes/panda_link3.obj"/></geometry></visual>
    <collision><origin xyz="0 0 -0.1"/><geometry><cylinder radius="0.06" length="0.16"/></geometry></collision>
    <collision><origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.055" length="0.12"/></geometry></collision>
  </link>

  <joint name="panda_joint4" type="revolute">
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/><parent link="panda_link3"/><child link="panda_link4"/>
    <axis xyz="0 0 1"/><limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175"/>
  </joint>
  <link name="panda_link4">
    <inertial><origin xyz="-5.317e-02 1.04419e-01 2.7454e-02"/><mass value="3.587895"/><inertia ixx="2.5853e-02" ixy="7.796e-03" ixz="-1.332e-03" iyy="1.9552e-02" iyz="8.641e-03" izz="2.8323e-02"/></inertial>
    <visual><geometry><mesh filename="meshes/panda_link4.obj"/></geometry></visual>
    <collision><origin xyz="0 0.07 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.055" length="0.1"/></geometry></collision>
  </link>

  <joint name="panda_joint5" type="revolute">
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/><parent link="panda_link4"/><child link="panda_link5"/>
    <axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <link name="panda_link5">
    <inertial><origin xyz="-1.1953e-02 4.1065e-02 -3.8437e-02"/><mass value="1.225946"/><inertia ixx="3.5549e-02" ixy="-2.117e-03" ixz="-4.037e-03" iyy="2.9474e-02" iyz="2.29e-04" izz="8.627e-03"/></inertial>
    <visual><geometry><mesh filename="meshes/panda_link5.obj"/></geometry></visual>
    <collision><origin xyz="0 0 -0.15"/><geometry><cylinder radius="0.055" length="0.24"/></geometry></collision>
    <collision><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.055" length="0.12"/></geometry></collision>
  </link>

  <joint name="panda_joint6" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><parent link="panda_link5"/><child link="panda_link6"/>
    <axis xyz="0 0 1"/><limit lower="-0.0175" upper="3.7525" effort="12" velocity="2.61"/>
  </joint>
  <link name="panda_link6">
    <inertial><origin xyz="6.0149e-02 -1.4117e-02 -1.0517e-02"/><mass value="1.666555"/><inertia ixx="1.964e-03" ixy="1.09e-04" ixz="-1.158e-03" iyy="4.354e-03" iyz="3.41e-04" izz="5.433e-03"/></inertial>
    <visual><geometry><mesh filename="meshes/panda_link6.obj"/></geometry></visual>
    <collision><origin xyz="0.044 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.05" length="0.088"/></geometry></collision>
    <collision><origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.1"/></geometry></collision>
  </link>

  <joint name="panda_joint7" type="revolute">
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/><parent link="panda_link6"/><child link="panda_link7"/>
    <axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <link name="panda_link7">
    <inertial><origin xyz="1.0517e-02 -4.252e-03 6.1597e-02"/><mass value="0.735522"/><inertia ixx="1.2516e-02" ixy="-4.28e-04" ixz="-1.196e-03" iyy="1.0027e-02" iyz="-7.41e-04" izz="4.815e-03"/></inertial>
    <visual><geometry><mesh filename="meshes/panda_link7.obj"/></geometry></visual>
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
    <visual><geometry><mesh filename="meshes/panda_hand.obj"/></geometry></visual>
    <collision><origin xyz="0 0 0.032"/><geometry><box size="0.05 0.2 0.045"/></geometry></collision>
  </link>

  <joint name="panda_finger_joint1" type="prismatic">
    <origin xyz="0 0 0.0584" rpy="0 0 0"/><parent link="panda_hand"/><child link="panda_leftfinger"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="100" velocity="0.2"/>
  </joint>
  <link name="panda_leftfinger">
    <inertial><origin xyz="0 0.0075 0.027"/><mass value="0.015"/><inertia ixx="3e-6" iyy="3e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/panda_leftfinger.obj"/></geometry></visual>
    <collision><origin xyz="0 0.0185 0.011"/><geometry><box size="0.022 0.015 0.02"/></geometry></collision>
    <collision><origin xyz="0 0.0068 0.0022"/><geometry><box size="0.022 0.0088 0.0038"/></geometry></collision>
    <collision><origin xyz="0 0.0159 0.02835" rpy="0.5235987755982988 0 0"/><geometry><box size="0.0175 0.007 0.0235"/></geometry></collision>
    <collision><origin xyz="0 0.00758 0.04525"/><geometry><box size="0.0175 0.0152 0.0185"/></geometry></collision>
  </link>

  <joint name="panda_finger_joint2" type="prismatic">
    <origin xyz="0 0 0.0584" rpy="0 0 0"/><parent link="panda_hand"/><child link="panda_rightfinger"/>
    <axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="100" velocity="0.2"/>
    <mimic joint="panda_finger_joint1"/>
  </joint>
  <link name="panda_rightfinger">
    <inertial><origin xyz="0 -0.0075 0.027"/><mass value="0.015"/><inertia ixx="3e-6" iyy="3e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/panda_rightfinger.obj"/></geometry></visual>
    <collision><origin xyz="0 -0.0185 0.011"/><geometry><box size="0.022 0.015 0.02"/></geometry></collision>
    <collision><origin xyz="0 -0.0068 0.0022"/><geometry><box size="0.022 0.0088 0.0038"/></geometry></collision>
    <collision><origin xyz="0 -0.0159 0.02835" rpy="-0.5235987755982988 0 0"/><geometry><box size="0.0175 0.007 0.0235"/></geometry></collision>
    <collision><origin xyz="0 -0.00758 0.04525"/><geometry><box size="0.0175 0.0152 0.0185"/></geometry></collision>
  </link>

  <joint name="panda_hand_tcp_joint" type="fixed">
    <origin xyz="0 0 0.1034" rpy="0 0 0"/><parent link="panda_hand"/><child link="panda_hand_tcp"/>
  </joint>
  <link name="panda_hand_tcp"/>
</robot>
