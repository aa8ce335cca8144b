<?xml version="1.0"?>
<!-- hybrid8 export: robot 'paper' from <default> (sha256 e342ff893ab3b1d4), URDF (a tree: the leg loops are open); see docs/export.md -->
<!-- Loop closures URDF cannot hold (each: the site on the first link coincides with the
     point on the second, both in the link's frame, m):
     leg1_loop: rod1 (1.04 0 0) = platform (0.1 0 0)
     leg2_loop: rod2 (1.04 0 0) = platform (-0.04999999999999998 0.08660254037844388 0)
     leg3_loop: rod3 (1.04 0 0) = platform (-0.050000000000000044 -0.08660254037844384 0)
     Actuated: phi1, phi2, phi3, theta1, theta2, theta3, theta4, theta5; every other joint is passive.
     Gravity (URDF has no element for it): 0 0 -9.81 m/s^2 in the base frame. -->
<robot name="paper">
  <link name="base">
    <visual>
      <origin xyz="0.095 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.19"/></geometry>
    </visual>
    <visual>
      <origin xyz="-0.04749999999999998 0.08227241335952168 0" rpy="0 1.5707963267948966 2.0943951023931953"/>
      <geometry><cylinder radius="0.02" length="0.19"/></geometry>
    </visual>
    <visual>
      <origin xyz="-0.04750000000000004 -0.08227241335952165 0" rpy="0 1.5707963267948966 -2.094395102393196"/>
      <geometry><cylinder radius="0.02" length="0.19000000000000003"/></geometry>
    </visual>
  </link>
  <joint name="phi1" type="revolute">
    <origin xyz="0.19 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1.0 0"/>
    <limit lower="-1.0471975511965976" upper="2.6179938779914944" effort="0" velocity="0"/>
    <parent link="base"/>
    <child link="input_link1"/>
  </joint>
  <link name="input_link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="6.666666666666667e-08" ixy="0" ixz="0" iyy="0.06666666666666667" iyz="0" izz="0.06666666666666667"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="1.0"/></geometry>
    </visual>
  </link>
  <link name="rod1__rod1_pitch">
  </link>
  <joint name="rod1_pitch" type="revolute">
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1.0 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0" velocity="0"/>
    <parent link="input_link1"/>
    <child link="rod1__rod1_pitch"/>
  </joint>
  <joint name="rod1_yaw" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0" velocity="0"/>
    <parent link="rod1__rod1_pitch"/>
    <child link="rod1"/>
  </joint>
  <link name="rod1">
    <inertial>
      <origin xyz="0.52 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="1.3520000000000002e-07" ixy="0" ixz="0" iyy="0.13520000000000001" iyz="0" izz="0.13520000000000001"/>
    </inertial>
    <visual>
      <origin xyz="0.52 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.01" length="1.04"/></geometry>
    </visual>
  </link>
  <link name="rod1_end"/>
  <joint name="rod1_end_site" type="fixed">
    <origin xyz="1.04 0 0" rpy="0 0 0"/>
    <parent link="rod1"/>
    <child link="rod1_end"/>
  </joint>
  <joint name="phi2" type="revolute">
    <origin xyz="-0.09499999999999996 0.16454482671904336 0" rpy="0 0 2.0943951023931953"/>
    <axis xyz="0 -1.0 0"/>
    <limit lower="-1.0471975511965976" upper="2.6179938779914944" effort="0" velocity="0"/>
    <parent link="base"/>
    <child link="input_link2"/>
  </joint>
  <link name="input_link2">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="6.666666666666667e-08" ixy="0" ixz="0" iyy="0.06666666666666667" iyz="0" izz="0.06666666666666667"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="1.0"/></geometry>
    </visual>
  </link>
  <link name="rod2__rod2_pitch">
  </link>
  <joint name="rod2_pitch" type="revolute">
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1.0 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0" velocity="0"/>
    <parent link="input_link2"/>
    <child link="rod2__rod2_pitch"/>
  </joint>
  <joint name="rod2_yaw" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0" velocity="0"/>
    <parent link="rod2__rod2_pitch"/>
    <child link="rod2"/>
  </joint>
  <link name="rod2">
    <inertial>
      <origin xyz="0.52 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="1.3520000000000002e-07" ixy="0" ixz="0" iyy="0.13520000000000001" iyz="0" izz="0.13520000000000001"/>
    </inertial>
    <visual>
      <origin xyz="0.52 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.01" length="1.04"/></geometry>
    </visual>
  </link>
  <link name="rod2_end"/>
  <joint name="rod2_end_site" type="fixed">
    <origin xyz="1.04 0 0" rpy="0 0 0"/>
    <parent link="rod2"/>
    <child link="rod2_end"/>
  </joint>
  <joint name="phi3" type="revolute">
    <origin xyz="-0.09500000000000008 -0.1645448267190433 0" rpy="0 0 4.1887902047863905"/>
    <axis xyz="0 -1.0 0"/>
    <limit lower="-1.0471975511965976" upper="2.6179938779914944" effort="0" velocity="0"/>
    <parent link="base"/>
    <child link="input_link3"/>
  </joint>
  <link name="input_link3">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="6.666666666666667e-08" ixy="0" ixz="0" iyy="0.06666666666666667" iyz="0" izz="0.06666666666666667"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="1.0"/></geometry>
    </visual>
  </link>
  <link name="rod3__rod3_pitch">
  </link>
  <joint name="rod3_pitch" type="revolute">
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1.0 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0" velocity="0"/>
    <parent link="input_link3"/>
    <child link="rod3__rod3_pitch"/>
  </joint>
  <joint name="rod3_yaw" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0" velocity="0"/>
    <parent link="rod3__rod3_pitch"/>
    <child link="rod3"/>
  </joint>
  <link name="rod3">
    <inertial>
      <origin xyz="0.52 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="1.3520000000000002e-07" ixy="0" ixz="0" iyy="0.13520000000000001" iyz="0" izz="0.13520000000000001"/>
    </inertial>
    <visual>
      <origin xyz="0.52 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.01" length="1.04"/></geometry>
    </visual>
  </link>
  <link name="rod3_end"/>
  <joint name="rod3_end_site" type="fixed">
    <origin xyz="1.04 0 0" rpy="0 0 0"/>
    <parent link="rod3"/>
    <child link="rod3_end"/>
  </joint>
  <link name="platform__platform_x">
  </link>
  <joint name="platform_x" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1.0 0 0"/>
    <limit lower="-2.13" upper="2.13" effort="0" velocity="0"/>
    <parent link="base"/>
    <child link="platform__platform_x"/>
  </joint>
  <link name="platform__platform_y">
  </link>
  <joint name="platform_y" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1.0 0"/>
    <limit lower="-2.13" upper="2.13" effort="0" velocity="0"/>
    <parent link="platform__platform_x"/>
    <child link="platform__platform_y"/>
  </joint>
  <joint name="platform_z" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-2.13" upper="2.13" effort="0" velocity="0"/>
    <parent link="platform__platform_y"/>
    <child link="platform"/>
  </joint>
  <link name="platform">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.015000000000000003" ixy="0" ixz="0" iyy="0.015000000000000003" iyz="0" izz="0.015000000000000003"/>
    </inertial>
    <visual>
      <origin xyz="0.05 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.1"/></geometry>
    </visual>
    <visual>
      <origin xyz="-0.02499999999999999 0.04330127018922194 0" rpy="0 1.5707963267948966 2.0943951023931953"/>
      <geometry><cylinder radius="0.015" length="0.1"/></geometry>
    </visual>
    <visual>
      <origin xyz="-0.025000000000000022 -0.04330127018922192 0" rpy="0 1.5707963267948966 -2.094395102393196"/>
      <geometry><cylinder radius="0.015" length="0.1"/></geometry>
    </visual>
    <visual>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.05"/></geometry>
    </visual>
  </link>
  <link name="platform_joint1"/>
  <joint name="platform_joint1_site" type="fixed">
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <parent link="platform"/>
    <child link="platform_joint1"/>
  </joint>
  <link name="platform_joint2"/>
  <joint name="platform_joint2_site" type="fixed">
    <origin xyz="-0.04999999999999998 0.08660254037844388 0" rpy="0 0 0"/>
    <parent link="platform"/>
    <child link="platform_joint2"/>
  </joint>
  <link name="platform_joint3"/>
  <joint name="platform_joint3_site" type="fixed">
    <origin xyz="-0.050000000000000044 -0.08660254037844384 0" rpy="0 0 0"/>
    <parent link="platform"/>
    <child link="platform_joint3"/>
  </joint>
  <joint name="arm_base_fixed" type="fixed">
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <parent link="platform"/>
    <child link="arm_base"/>
  </joint>
  <link name="arm_base">
  </link>
  <joint name="theta1" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="0" velocity="0"/>
    <parent link="arm_base"/>
    <child link="link1"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0035" ixy="0" ixz="0" iyy="0.0035" iyz="0" izz="0.0036"/>
    </inertial>
  </link>
  <joint name="theta2" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-0.3490658503988659" upper="3.490658503988659" effort="0" velocity="0"/>
    <parent link="link1"/>
    <child link="link2"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.155 0 0" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0135" iyz="0" izz="0.0135"/>
    </inertial>
    <visual>
      <origin xyz="0.155 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.31"/></geometry>
    </visual>
  </link>
  <joint name="theta3" type="revolute">
    <origin xyz="0.31 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="0" velocity="0"/>
    <parent link="link2"/>
    <child link="link3"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0 -0.185 0" rpy="0 0 0"/>
      <mass value="1.4"/>
      <inertia ixx="0.0165" ixy="0" ixz="0" iyy="0.0009" iyz="0" izz="0.0165"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.185 0" rpy="0 1.5707963267948966 -1.5707963267948966"/>
      <geometry><cylinder radius="0.025" length="0.37"/></geometry>
    </visual>
  </link>
  <joint name="theta4" type="revolute">
    <origin xyz="0 -0.37 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0" velocity="0"/>
    <parent link="link3"/>
    <child link="link4"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0009" ixy="0" ixz="0" iyy="0.0009" iyz="0" izz="0.0006"/>
    </inertial>
  </link>
  <joint name="theta5" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1.0"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="0" velocity="0"/>
    <parent link="link4"/>
    <child link="link5"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0.07 0 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0011" iyz="0" izz="0.0011"/>
    </inertial>
    <visual>
      <origin xyz="0.07 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.14"/></geometry>
    </visual>
  </link>
  <link name="tool"/>
  <joint name="tool_site" type="fixed">
    <origin xyz="0.14 0 0" rpy="0 0 0"/>
    <parent link="link5"/>
    <child link="tool"/>
  </joint>
</robot>
