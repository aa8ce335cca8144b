<!-- hybrid8 export: robot 'paper' from <default> (sha256 e342ff893ab3b1d4), MuJoCo MJCF; see docs/export.md -->
<!-- The platform translates on three slides (its orientation is what the parallelograms
     keep); each leg's parallelogram is one rod on a universal joint at the elbow, its end
     tied to the platform joint by a connect equality: mobility 3 (docs/export.md). -->
<mujoco model="paper">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast">
    <flag contact="disable"/>
  </option>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="1 1 1" rgb2="0.75 0.82 0.9" width="64" height="64"/>
  </asset>
  <default>
    <geom type="capsule" contype="0" conaffinity="0"/>
    <site size="0.012" rgba="0.9 0.3 0.1 1"/>
  </default>
  <worldbody>
    <light pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="2 2 0.01" rgba="0.9 0.9 0.9 1"/>
    <body name="base" pos="0 0 0">
      <geom fromto="0 0 0 0.19 0 0" size="0.02" rgba="0.17 0.63 0.17 1"/>
      <geom fromto="0 0 0 -0.09499999999999996 0.16454482671904336 0" size="0.02" rgba="0.17 0.63 0.17 1"/>
      <geom fromto="0 0 0 -0.09500000000000008 -0.1645448267190433 0" size="0.02" rgba="0.17 0.63 0.17 1"/>
      <body name="input_link1" pos="0.19 0 0">
        <inertial pos="0.5 0 0" mass="0.8" fullinertia="6.666666666666667e-08 0.06666666666666667 0.06666666666666667 0 0 0"/>
        <joint name="phi1" type="hinge" axis="0 -1.0 0" range="-1.0471975511965976 2.6179938779914944"/>
        <geom fromto="0 0 0 1.0 0 0" size="0.02" rgba="0.12 0.47 0.71 1"/>
        <body name="rod1" pos="1.0 0 0">
          <inertial pos="0.52 0 0" mass="0.5" fullinertia="1.3520000000000002e-07 0.13520000000000001 0.13520000000000001 0 0 0"/>
          <joint name="rod1_pitch" type="hinge" axis="0 -1.0 0"/>
          <joint name="rod1_yaw" type="hinge" axis="0 0 1.0"/>
          <geom fromto="0 0 0 1.04 0 0" size="0.01" rgba="0.5 0.5 0.5 1"/>
          <site name="rod1_end" pos="1.04 0 0"/>
        </body>
      </body>
      <body name="input_link2" pos="-0.09499999999999996 0.16454482671904336 0" quat="0.5000000000000001 0 0 0.8660254037844386">
        <inertial pos="0.5 0 0" mass="0.8" fullinertia="6.666666666666667e-08 0.06666666666666667 0.06666666666666667 0 0 0"/>
        <joint name="phi2" type="hinge" axis="0 -1.0 0" range="-1.0471975511965976 2.6179938779914944"/>
        <geom fromto="0 0 0 1.0 0 0" size="0.02" rgba="0.12 0.47 0.71 1"/>
        <body name="rod2" pos="1.0 0 0">
          <inertial pos="0.52 0 0" mass="0.5" fullinertia="1.3520000000000002e-07 0.13520000000000001 0.13520000000000001 0 0 0"/>
          <joint name="rod2_pitch" type="hinge" axis="0 -1.0 0"/>
          <joint name="rod2_yaw" type="hinge" axis="0 0 1.0"/>
          <geom fromto="0 0 0 1.04 0 0" size="0.01" rgba="0.5 0.5 0.5 1"/>
          <site name="rod2_end" pos="1.04 0 0"/>
        </body>
      </body>
      <body name="input_link3" pos="-0.09500000000000008 -0.1645448267190433 0" quat="-0.4999999999999998 0 0 0.8660254037844387">
        <inertial pos="0.5 0 0" mass="0.8" fullinertia="6.666666666666667e-08 0.06666666666666667 0.06666666666666667 0 0 0"/>
        <joint name="phi3" type="hinge" axis="0 -1.0 0" range="-1.0471975511965976 2.6179938779914944"/>
        <geom fromto="0 0 0 1.0 0 0" size="0.02" rgba="0.12 0.47 0.71 1"/>
        <body name="rod3" pos="1.0 0 0">
          <inertial pos="0.52 0 0" mass="0.5" fullinertia="1.3520000000000002e-07 0.13520000000000001 0.13520000000000001 0 0 0"/>
          <joint name="rod3_pitch" type="hinge" axis="0 -1.0 0"/>
          <joint name="rod3_yaw" type="hinge" axis="0 0 1.0"/>
          <geom fromto="0 0 0 1.04 0 0" size="0.01" rgba="0.5 0.5 0.5 1"/>
          <site name="rod3_end" pos="1.04 0 0"/>
        </body>
      </body>
      <body name="platform" pos="0 0 0">
        <inertial pos="0 0 0" mass="3.0" fullinertia="0.015000000000000003 0.015000000000000003 0.015000000000000003 0 0 0"/>
        <joint name="platform_x" type="slide" axis="1.0 0 0"/>
        <joint name="platform_y" type="slide" axis="0 1.0 0"/>
        <joint name="platform_z" type="slide" axis="0 0 1.0"/>
        <geom fromto="0 0 0 0.1 0 0" size="0.015" rgba="0.17 0.63 0.17 1"/>
        <geom fromto="0 0 0 -0.04999999999999998 0.08660254037844388 0" size="0.015" rgba="0.17 0.63 0.17 1"/>
        <geom fromto="0 0 0 -0.050000000000000044 -0.08660254037844384 0" size="0.015" rgba="0.17 0.63 0.17 1"/>
        <geom fromto="0 0 0 0 0 0.05" size="0.03" rgba="0.17 0.63 0.17 1"/>
        <site name="platform_joint1" pos="0.1 0 0"/>
        <site name="platform_joint2" pos="-0.04999999999999998 0.08660254037844388 0"/>
        <site name="platform_joint3" pos="-0.050000000000000044 -0.08660254037844384 0"/>
        <body name="arm_base" pos="0 0 0.05">
          <body name="link1" pos="0 0 0">
            <inertial pos="0 0 -0.025" mass="2.0" fullinertia="0.0035 0.0035 0.0036 0 0 0"/>
            <joint name="theta1" type="hinge" axis="0 0 1.0" range="-2.9670597283903604 2.9670597283903604"/>
            <body name="link2" pos="0 0 0" quat="0.7071067811865476 0.7071067811865476 0 0">
              <inertial pos="0.155 0 0" mass="1.6" fullinertia="0.001 0.0135 0.0135 0 0 0"/>
              <joint name="theta2" type="hinge" axis="0 0 1.0" range="-0.3490658503988659 3.490658503988659"/>
              <geom fromto="0 0 0 0.31 0 0" size="0.025" rgba="0.84 0.15 0.16 1"/>
              <body name="link3" pos="0.31 0 0">
                <inertial pos="0 -0.185 0" mass="1.4" fullinertia="0.0165 0.0009 0.0165 0 0 0"/>
                <joint name="theta3" type="hinge" axis="0 0 1.0" range="-2.9670597283903604 2.9670597283903604"/>
                <geom fromto="0 0 0 0 -0.37 0" size="0.025" rgba="0.84 0.15 0.16 1"/>
                <body name="link4" pos="0 -0.37 0" quat="0.7071067811865476 0.7071067811865476 0 0">
                  <inertial pos="0 0 0.02" mass="0.8" fullinertia="0.0009 0.0009 0.0006 0 0 0"/>
                  <joint name="theta4" type="hinge" axis="0 0 1.0" range="-3.141592653589793 3.141592653589793"/>
                  <body name="link5" pos="0 0 0" quat="0.7071067811865476 0.7071067811865476 0 0">
                    <inertial pos="0.07 0 0" mass="0.6" fullinertia="0.0002 0.0011 0.0011 0 0 0"/>
                    <joint name="theta5" type="hinge" axis="0 0 1.0" range="-2.0943951023931953 2.0943951023931953"/>
                    <geom fromto="0 0 0 0.14 0 0" size="0.025" rgba="0.84 0.15 0.16 1"/>
                    <site name="tool" pos="0.14 0 0"/>
                    <geom name="tool_axis" fromto="0.14 0 0 0.29000000000000004 0 0" size="0.008" rgba="1 0.5 0.05 1"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <connect name="leg1_loop" site1="rod1_end" site2="platform_joint1" solref="0.005 1.0" solimp="0.99 0.999 0.001"/>
    <connect name="leg2_loop" site1="rod2_end" site2="platform_joint2" solref="0.005 1.0" solimp="0.99 0.999 0.001"/>
    <connect name="leg3_loop" site1="rod3_end" site2="platform_joint3" solref="0.005 1.0" solimp="0.99 0.999 0.001"/>
  </equality>
  <actuator>
    <motor name="phi1" joint="phi1"/>
    <motor name="phi2" joint="phi2"/>
    <motor name="phi3" joint="phi3"/>
    <motor name="theta1" joint="theta1"/>
    <motor name="theta2" joint="theta2"/>
    <motor name="theta3" joint="theta3"/>
    <motor name="theta4" joint="theta4"/>
    <motor name="theta5" joint="theta5"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="1.2217304763960306 0.656854579987213 -0.36368322832653227 1.4835298641951802 0.6644095133528325 0.06335514133869205 1.1344640137963142 0.7018868806643632 0.2967420351411937 0.13755783631572294 -0.36994771597597964 1.8659920525003706 0.7853981633974483 0.8726646259971648 2.792526803190927 1.0471975511965976 0.6108652381980153"/>
  </keyframe>
</mujoco>
