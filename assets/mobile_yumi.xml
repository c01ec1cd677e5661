<!--
  Mobile ABB YuMi (IRB 14000) on an omnidirectional base, written for hoi-assist-env from
  primitives. Numbers come from the published kinematic description (joint origins, axes,
  limits; see README "Robot model") and the Ridgeback datasheet figures; no mesh is used.

  Frames and conventions
  - Every arm body sits at its joint's origin and rotates about its own z axis, exactly as
    the reference description: the same joint values give the same link poses.
  - Joint origins are written as quaternions; each comment gives the reference rpy
    (fixed-axis roll-pitch-yaw, radians) it was converted from.
  - Units: metres, kilograms, radians, seconds.

  Actuation (all controls are velocities, limits enforced by ctrlrange):
  - base_x / base_y / base_yaw: velocity actuators on the planar joints (world frame),
    |v| <= 1.0 m/s, |w| <= 4.0 rad/s; the force/torque limit equals total mass x 1.0 m/s^2
    (yaw: inertia x 25 rad/s^2), so the acceleration limit is physical, not a software clamp.
  - yumi_joint_*: integrated-velocity position servos (intvelocity). ctrl is the setpoint
    velocity, limited to the published joint velocity limits; the activation is the position
    setpoint, clamped to the joint range; force = kp (setpoint - q) - kv qdot.
    Gravity is compensated through the actuators (as the real controller does).
  - gripper_r / gripper_l: integrated-velocity servo on the mean finger opening (a fixed
    tendon), |v| <= 25 mm/s, setpoint 0..25 mm per finger; tendon force limit 40 N, i.e.
    20 N on each finger. Each finger's origin is 6.5 mm off the gripper's centre line (the
    URDF's (0, -+0.0065, 0.0837)); its pad is shifted back by those 6.5 mm in the finger's
    frame, so the two 19 mm pads face each other across the centre line, as the real fingers'
    L-shaped bodies put them. Pads at the finger origins overlapped by 6 mm only: a cup held
    5 mm off centre touched one pad's edge and was squeezed out over ~20 s of carrying and
    placing (the fingers closed 4.6 mm on it) until the grip check took it for lost.

  Collision bits: robot geoms contype 2, conaffinity 15 (world 1, robot 2, objects 4, human 8).
-->
<mujoco model="mobile_yumi">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0020833333333333333" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <default>
    <default class="robot">
      <geom contype="2" conaffinity="15" condim="3" friction="0.6 0.01 0.0001" group="2"/>
      <joint damping="0.5" frictionloss="0.05" solreflimit="0.008 1"/>
      <site group="4"/>
      <default class="arm_shell">
        <geom material="yumi_shell"/>
      </default>
      <default class="arm_ring">
        <geom material="yumi_ring" type="cylinder"/>
      </default>
      <default class="body_shell">
        <geom material="yumi_body_grey"/>
      </default>
      <default class="finger">
        <geom material="finger_pad" condim="4" friction="1.2 0.02 0.0002" solref="0.004 1"
              solimp="0.95 0.99 0.001"/>
        <joint type="slide" axis="-1 0 0" range="0 0.025" damping="2" armature="0.25"
               frictionloss="0"/>
      </default>
      <default class="base_visual">
        <geom contype="0" conaffinity="0" material="base_dark"/>
      </default>
    </default>
    <default class="j_big">
      <joint armature="0.15" damping="1.0" actuatorgravcomp="true"/>
      <intvelocity kp="600" dampratio="1" forcerange="-42 42"/>
    </default>
    <default class="j_small">
      <joint armature="0.04" damping="0.3" actuatorgravcomp="true"/>
      <intvelocity kp="150" dampratio="1" forcerange="-12 12"/>
    </default>
  </default>

  <asset>
    <material name="yumi_shell" rgba="0.86 0.86 0.85 1" specular="0.3" shininess="0.4"/>
    <material name="yumi_ring" rgba="0.28 0.29 0.31 1"/>
    <material name="yumi_body_grey" rgba="0.80 0.80 0.79 1" specular="0.3"/>
    <material name="yumi_accent" rgba="0.95 0.55 0.10 1"/>
    <material name="gripper_dark" rgba="0.18 0.18 0.20 1"/>
    <material name="finger_pad" rgba="0.55 0.57 0.60 1"/>
    <material name="base_dark" rgba="0.16 0.17 0.18 1"/>
    <material name="base_yellow" rgba="0.93 0.72 0.12 1"/>
    <material name="camera_black" rgba="0.05 0.05 0.06 1"/>
  </asset>

  <worldbody>
    <!-- Omnidirectional base: origin on the floor below the chassis centre, x forward. -->
    <body name="mobile_base" childclass="robot">
      <joint name="base_x" type="slide" axis="1 0 0" damping="0" frictionloss="0" armature="0"/>
      <joint name="base_y" type="slide" axis="0 1 0" damping="0" frictionloss="0" armature="0"/>
      <joint name="base_yaw" type="hinge" axis="0 0 1" damping="0" frictionloss="0" armature="0"/>
      <!-- Chassis 0.960 x 0.793 x 0.216 m, 165 kg, 3 cm ground clearance. -->
      <geom name="base_chassis" type="box" size="0.48 0.3965 0.108" pos="0 0 0.138" mass="165"
            material="base_dark"/>
      <geom name="base_top_plate" type="box" size="0.47 0.386 0.004" pos="0 0 0.25" mass="0"
            material="base_yellow" contype="0" conaffinity="0"/>
      <geom name="base_wheel_fl" class="base_visual" type="cylinder" size="0.0759 0.04"
            pos="0.32 0.30 0.0759" quat="0.7071068 0.7071068 0 0" mass="0"/>
      <geom name="base_wheel_fr" class="base_visual" type="cylinder" size="0.0759 0.04"
            pos="0.32 -0.30 0.0759" quat="0.7071068 0.7071068 0 0" mass="0"/>
      <geom name="base_wheel_rl" class="base_visual" type="cylinder" size="0.0759 0.04"
            pos="-0.32 0.30 0.0759" quat="0.7071068 0.7071068 0 0" mass="0"/>
      <geom name="base_wheel_rr" class="base_visual" type="cylinder" size="0.0759 0.04"
            pos="-0.32 -0.30 0.0759" quat="0.7071068 0.7071068 0 0" mass="0"/>
      <!-- Pedestal carrying YuMi's base at (0.285, 0, 0.528), and the camera mast. -->
      <geom name="base_pedestal" type="box" size="0.17 0.21 0.139" pos="0.285 0 0.391" mass="8"
            material="base_dark"/>
      <geom name="base_mast" type="cylinder" size="0.022 0.66" pos="-0.08 0 0.91" mass="2"
            material="base_dark"/>
      <geom name="head_camera_housing" type="box" size="0.025 0.06 0.018" pos="-0.06 0 1.585"
            mass="0.3" material="camera_black"/>
      <!-- RGB-D camera over the arms: looks forward (+x), pitched 30 degrees down. -->
      <camera name="robot_head" pos="-0.03 0 1.585" xyaxes="0 -1 0 0.5 0 0.8660254"
              fovy="58"/>
      <site name="robot_head_optical" pos="-0.03 0 1.585"/>

      <!-- YuMi body (IRB 14000 torso), origin at the bottom of its base. ~20.4 kg. -->
      <body name="yumi_body" pos="0.285 0 0.528" childclass="body_shell">
        <geom name="yumi_body_base" type="box" size="0.17 0.24 0.05" pos="0.01 0 0.05" mass="11"/>
        <geom name="yumi_body_torso" type="box" size="0.11 0.15 0.13" pos="-0.03 0 0.23" mass="8"/>
        <geom name="yumi_body_shoulders" type="box" size="0.085 0.085 0.05" pos="-0.01 0 0.40"
              mass="2.4"/>
        <geom name="yumi_body_head" type="cylinder" size="0.06 0.02" pos="-0.04 0 0.47"
              mass="1" material="yumi_ring"/>
        <geom name="yumi_body_badge" type="box" size="0.002 0.06 0.02" pos="0.081 0 0.30"
              mass="0" material="yumi_accent" contype="0" conaffinity="0"/>

        <!-- ======================= right arm ======================= -->
        <!-- rpy -0.9795 -0.5682 -2.3155 -->
        <body name="yumi_link_1_r" gravcomp="1" pos="0.05355 -0.0725 0.41492"
              quat="0.2192545763 -0.4077963604 0.3142898282 -0.8287650228" childclass="arm_shell">
          <joint name="yumi_joint_1_r" class="j_big" range="-2.94087978961 2.94087978961"/>
          <geom class="arm_ring" size="0.05 0.03" pos="0 0 0.03" mass="0.4"/>
          <geom type="capsule" size="0.046" fromto="0 0 0.03 0.03 0 0.1" mass="1.5"/>
          <!-- rpy 1.5708 0 0 -->
          <body name="yumi_link_2_r" gravcomp="1" pos="0.03 0 0.1" quat="0.7071067812 0.7071067812 0 0">
            <joint name="yumi_joint_2_r" class="j_big" range="-2.50454747661 0.759218224618"/>
            <geom class="arm_ring" size="0.047 0.035" mass="0.4"/>
            <geom type="capsule" size="0.043" fromto="0 0.02 0 -0.03 0.14 0" mass="1.3"/>
            <!-- rpy -1.5708 0 0 -->
            <body name="yumi_link_3_r" gravcomp="1" pos="-0.03 0.17283 0" quat="0.7071067812 -0.7071067812 0 0">
              <joint name="yumi_joint_7_r" class="j_big" range="-2.94087978961 2.94087978961"/>
              <geom class="arm_ring" size="0.043 0.02" pos="0 0 -0.005" mass="0.3"/>
              <geom type="capsule" size="0.04" fromto="0 0 0.0 -0.04188 0 0.06" mass="1.1"/>
              <!-- rpy 1.5708 -1.5708 0 -->
              <body name="yumi_link_4_r" gravcomp="1" pos="-0.04188 0 0.07873" quat="0.5 0.5 -0.5 0.5">
                <joint name="yumi_joint_3_r" class="j_big" range="-2.15548162621 1.3962634016"/>
                <geom class="arm_ring" size="0.042 0.036" mass="0.3"/>
                <geom type="capsule" size="0.037" fromto="0 0.03 0 0.0405 0.14 0" mass="0.9"/>
                <!-- rpy -1.5708 0 0 -->
                <body name="yumi_link_5_r" gravcomp="1" pos="0.0405 0.16461 0" quat="0.7071067812 -0.7071067812 0 0">
                  <joint name="yumi_joint_4_r" class="j_small" range="-5.06145483078 5.06145483078"/>
                  <geom class="arm_ring" size="0.036 0.012" pos="0 0 0.0" mass="0.15"/>
                  <geom type="capsule" size="0.033" fromto="0 0 0.01 -0.027 0 0.075" mass="0.6"/>
                  <!-- rpy 1.5708 0 0 -->
                  <body name="yumi_link_6_r" gravcomp="1" pos="-0.027 0 0.10039" quat="0.7071067812 0.7071067812 0 0">
                    <joint name="yumi_joint_5_r" class="j_small" range="-1.53588974176 2.40855436775"/>
                    <geom class="arm_ring" size="0.032 0.03" mass="0.25"/>
                    <geom type="capsule" size="0.028" fromto="0 0 0 0.02 0.012 0" mass="0.2"/>
                    <!-- rpy -1.5708 0 0 -->
                    <body name="yumi_link_7_r" gravcomp="1" pos="0.027 0.029 0" quat="0.7071067812 -0.7071067812 0 0">
                      <joint name="yumi_joint_6_r" class="j_small" range="-3.99680398707 3.99680398707"/>
                      <geom class="arm_ring" size="0.028 0.0035" pos="0 0 0.0035" mass="0.1"/>
                      <site name="yumi_flange_r" pos="0 0 0.007"/>
                      <!-- Servo gripper on the flange at (0, 0, 0.007), rpy 0 0 pi. 0.215 kg. -->
                      <body name="gripper_r_base" gravcomp="1" pos="0 0 0.007" quat="0 0 0 1">
                        <geom name="gripper_r_housing" type="box" size="0.036 0.026 0.038"
                              pos="0 0 0.042" mass="0.185" material="gripper_dark"/>
                        <geom type="box" size="0.03 0.012 0.003" pos="0 0 0.0815" mass="0.01"
                              material="gripper_dark"/>
                        <!-- TCP 114.2 mm from the flange (this mount, 0.521 m from joint 1 at q = 0). -->
                        <site name="gripper_r_tcp" pos="0 0 0.1142" size="0.004" rgba="1 0 0 1"/>
                        <body name="gripper_r_finger_r" gravcomp="1" pos="0 -0.0065 0.0837" childclass="finger">
                          <joint name="gripper_r_joint"/>
                          <geom name="gripper_r_pad_r" type="box" size="0.004 0.0095 0.0235"
                                pos="-0.004 0.0065 0.0235" mass="0.01"/>
                        </body>
                        <body name="gripper_r_finger_l" gravcomp="1" pos="0 0.0065 0.0837" quat="0 0 0 1"
                              childclass="finger">
                          <joint name="gripper_r_joint_m"/>
                          <geom name="gripper_r_pad_l" type="box" size="0.004 0.0095 0.0235"
                                pos="-0.004 0.0065 0.0235" mass="0.01"/>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>

        <!-- ======================= left arm ======================= -->
        <!-- rpy 0.9781 -0.5716 2.3180 -->
        <body name="yumi_link_1_l" gravcomp="1" pos="0.05355 0.0725 0.41492"
              quat="0.2176323598 0.4084802801 0.3134367344 0.8291787686" childclass="arm_shell">
          <joint name="yumi_joint_1_l" class="j_big" range="-2.94087978961 2.94087978961"/>
          <geom class="arm_ring" size="0.05 0.03" pos="0 0 0.03" mass="0.4"/>
          <geom type="capsule" size="0.046" fromto="0 0 0.03 0.03 0 0.1" mass="1.5"/>
          <body name="yumi_link_2_l" gravcomp="1" pos="0.03 0 0.1" quat="0.7071067812 0.7071067812 0 0">
            <joint name="yumi_joint_2_l" class="j_big" range="-2.50454747661 0.759218224618"/>
            <geom class="arm_ring" size="0.047 0.035" mass="0.4"/>
            <geom type="capsule" size="0.043" fromto="0 0.02 0 -0.03 0.14 0" mass="1.3"/>
            <body name="yumi_link_3_l" gravcomp="1" pos="-0.03 0.17283 0" quat="0.7071067812 -0.7071067812 0 0">
              <joint name="yumi_joint_7_l" class="j_big" range="-2.94087978961 2.94087978961"/>
              <geom class="arm_ring" size="0.043 0.02" pos="0 0 -0.005" mass="0.3"/>
              <geom type="capsule" size="0.04" fromto="0 0 0.0 -0.04188 0 0.06" mass="1.1"/>
              <body name="yumi_link_4_l" gravcomp="1" pos="-0.04188 0 0.07873" quat="0.5 0.5 -0.5 0.5">
                <joint name="yumi_joint_3_l" class="j_big" range="-2.15548162621 1.3962634016"/>
                <geom class="arm_ring" size="0.042 0.036" mass="0.3"/>
                <geom type="capsule" size="0.037" fromto="0 0.03 0 0.0405 0.14 0" mass="0.9"/>
                <body name="yumi_link_5_l" gravcomp="1" pos="0.0405 0.16461 0" quat="0.7071067812 -0.7071067812 0 0">
                  <joint name="yumi_joint_4_l" class="j_small" range="-5.06145483078 5.06145483078"/>
                  <geom class="arm_ring" size="0.036 0.012" pos="0 0 0.0" mass="0.15"/>
                  <geom type="capsule" size="0.033" fromto="0 0 0.01 -0.027 0 0.075" mass="0.6"/>
                  <body name="yumi_link_6_l" gravcomp="1" pos="-0.027 0 0.10039" quat="0.7071067812 0.7071067812 0 0">
                    <joint name="yumi_joint_5_l" class="j_small" range="-1.53588974176 2.40855436775"/>
                    <geom class="arm_ring" size="0.032 0.03" mass="0.25"/>
                    <geom type="capsule" size="0.028" fromto="0 0 0 0.02 0.012 0" mass="0.2"/>
                    <body name="yumi_link_7_l" gravcomp="1" pos="0.027 0.029 0" quat="0.7071067812 -0.7071067812 0 0">
                      <joint name="yumi_joint_6_l" class="j_small" range="-3.99680398707 3.99680398707"/>
                      <geom class="arm_ring" size="0.028 0.0035" pos="0 0 0.0035" mass="0.1"/>
                      <site name="yumi_flange_l" pos="0 0 0.007"/>
                      <body name="gripper_l_base" gravcomp="1" pos="0 0 0.007" quat="0 0 0 1">
                        <geom name="gripper_l_housing" type="box" size="0.036 0.026 0.038"
                              pos="0 0 0.042" mass="0.185" material="gripper_dark"/>
                        <geom type="box" size="0.03 0.012 0.003" pos="0 0 0.0815" mass="0.01"
                              material="gripper_dark"/>
                        <site name="gripper_l_tcp" pos="0 0 0.1142" size="0.004" rgba="0 0 1 1"/>
                        <body name="gripper_l_finger_r" gravcomp="1" pos="0 -0.0065 0.0837" childclass="finger">
                          <joint name="gripper_l_joint"/>
                          <geom name="gripper_l_pad_r" type="box" size="0.004 0.0095 0.0235"
                                pos="-0.004 0.0065 0.0235" mass="0.01"/>
                        </body>
                        <body name="gripper_l_finger_l" gravcomp="1" pos="0 0.0065 0.0837" quat="0 0 0 1"
                              childclass="finger">
                          <joint name="gripper_l_joint_m"/>
                          <geom name="gripper_l_pad_l" type="box" size="0.004 0.0095 0.0235"
                                pos="-0.004 0.0065 0.0235" mass="0.01"/>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="gripper_r_finger_r" body2="gripper_r_finger_l"/>
    <exclude body1="gripper_l_finger_r" body2="gripper_l_finger_l"/>
    <exclude body1="mobile_base" body2="yumi_link_1_r"/>
    <exclude body1="mobile_base" body2="yumi_link_1_l"/>
    <exclude body1="yumi_body" body2="yumi_link_2_r"/>
    <exclude body1="yumi_body" body2="yumi_link_2_l"/>
    <exclude body1="yumi_link_1_r" body2="yumi_link_3_r"/>
    <exclude body1="yumi_link_2_r" body2="yumi_link_4_r"/>
    <exclude body1="yumi_link_3_r" body2="yumi_link_5_r"/>
    <exclude body1="yumi_link_4_r" body2="yumi_link_6_r"/>
    <exclude body1="yumi_link_5_r" body2="yumi_link_7_r"/>
    <exclude body1="yumi_link_6_r" body2="gripper_r_base"/>
    <exclude body1="yumi_link_5_r" body2="gripper_r_base"/>
    <exclude body1="yumi_link_1_l" body2="yumi_link_3_l"/>
    <exclude body1="yumi_link_2_l" body2="yumi_link_4_l"/>
    <exclude body1="yumi_link_3_l" body2="yumi_link_5_l"/>
    <exclude body1="yumi_link_4_l" body2="yumi_link_6_l"/>
    <exclude body1="yumi_link_5_l" body2="yumi_link_7_l"/>
    <exclude body1="yumi_link_6_l" body2="gripper_l_base"/>
    <exclude body1="yumi_link_5_l" body2="gripper_l_base"/>
  </contact>

  <tendon>
    <!-- Mean finger opening per gripper (m): 0 closed, 0.025 fully open (50 mm stroke). -->
    <fixed name="gripper_r_opening">
      <joint joint="gripper_r_joint" coef="0.5"/>
      <joint joint="gripper_r_joint_m" coef="0.5"/>
    </fixed>
    <fixed name="gripper_l_opening">
      <joint joint="gripper_l_joint" coef="0.5"/>
      <joint joint="gripper_l_joint_m" coef="0.5"/>
    </fixed>
  </tendon>

  <equality>
    <!-- Fingers move symmetrically (the real gripper's single drive). -->
    <joint joint1="gripper_r_joint_m" joint2="gripper_r_joint" polycoef="0 1 0 0 0"
           solref="0.005 1"/>
    <joint joint1="gripper_l_joint_m" joint2="gripper_l_joint" polycoef="0 1 0 0 0"
           solref="0.005 1"/>
  </equality>

  <actuator>
    <!-- Base: world-frame planar velocities. forcerange = 213 kg (whole robot) x 1 m/s^2;
         yaw torque = 700 N m = Izz (about 28 kg m^2 with the arms at home and the slides
         reacting) x 25 rad/s^2; the achieved limit varies by a few percent with the arm pose. -->
    <velocity name="base_x" joint="base_x" kv="3000" ctrlrange="-1.0 1.0" forcerange="-213 213"/>
    <velocity name="base_y" joint="base_y" kv="3000" ctrlrange="-1.0 1.0" forcerange="-213 213"/>
    <velocity name="base_yaw" joint="base_yaw" kv="800" ctrlrange="-4.0 4.0" forcerange="-700 700"/>

    <intvelocity name="yumi_joint_1_r" joint="yumi_joint_1_r" class="j_big" ctrlrange="-3.14159265359 3.14159265359" actrange="-2.94087978961 2.94087978961"/>
    <intvelocity name="yumi_joint_2_r" joint="yumi_joint_2_r" class="j_big" ctrlrange="-3.14159265359 3.14159265359" actrange="-2.50454747661 0.759218224618"/>
    <intvelocity name="yumi_joint_7_r" joint="yumi_joint_7_r" class="j_big" ctrlrange="-3.14159265359 3.14159265359" actrange="-2.94087978961 2.94087978961"/>
    <intvelocity name="yumi_joint_3_r" joint="yumi_joint_3_r" class="j_big" ctrlrange="-3.14159265359 3.14159265359" actrange="-2.15548162621 1.3962634016"/>
    <intvelocity name="yumi_joint_4_r" joint="yumi_joint_4_r" class="j_small" ctrlrange="-6.98131700798 6.98131700798" actrange="-5.06145483078 5.06145483078"/>
    <intvelocity name="yumi_joint_5_r" joint="yumi_joint_5_r" class="j_small" ctrlrange="-6.98131700798 6.98131700798" actrange="-1.53588974176 2.40855436775"/>
    <intvelocity name="yumi_joint_6_r" joint="yumi_joint_6_r" class="j_small" ctrlrange="-6.98131700798 6.98131700798" actrange="-3.99680398707 3.99680398707"/>
    <intvelocity name="yumi_joint_1_l" joint="yumi_joint_1_l" class="j_big" ctrlrange="-3.14159265359 3.14159265359" actrange="-2.94087978961 2.94087978961"/>
    <intvelocity name="yumi_joint_2_l" joint="yumi_joint_2_l" class="j_big" ctrlrange="-3.14159265359 3.14159265359" actrange="-2.50454747661 0.759218224618"/>
    <intvelocity name="yumi_joint_7_l" joint="yumi_joint_7_l" class="j_big" ctrlrange="-3.14159265359 3.14159265359" actrange="-2.94087978961 2.94087978961"/>
    <intvelocity name="yumi_joint_3_l" joint="yumi_joint_3_l" class="j_big" ctrlrange="-3.14159265359 3.14159265359" actrange="-2.15548162621 1.3962634016"/>
    <intvelocity name="yumi_joint_4_l" joint="yumi_joint_4_l" class="j_small" ctrlrange="-6.98131700798 6.98131700798" actrange="-5.06145483078 5.06145483078"/>
    <intvelocity name="yumi_joint_5_l" joint="yumi_joint_5_l" class="j_small" ctrlrange="-6.98131700798 6.98131700798" actrange="-1.53588974176 2.40855436775"/>
    <intvelocity name="yumi_joint_6_l" joint="yumi_joint_6_l" class="j_small" ctrlrange="-6.98131700798 6.98131700798" actrange="-3.99680398707 3.99680398707"/>

    <intvelocity name="gripper_r" tendon="gripper_r_opening" kp="16000" dampratio="1"
                 ctrlrange="-0.025 0.025" actrange="0 0.025" forcerange="-40 40"/>
    <intvelocity name="gripper_l" tendon="gripper_l_opening" kp="16000" dampratio="1"
                 ctrlrange="-0.025 0.025" actrange="0 0.025" forcerange="-40 40"/>
  </actuator>
</mujoco>
