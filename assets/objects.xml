<!--
  Household and lab objects for hoi-assist-env, from primitives, with realistic sizes and masses.
  Every object is a free body whose origin is the centre of its bottom face (so it rests on a
  surface when its body sits at the surface height), object frame x forward, z up.

  <name>_grasp sites give the robot grasp frame: z = gripper approach direction (into the
  object), x = finger closing direction. The YuMi gripper opens 50 mm, so each grasp spans a
  part narrower than that (see README "Objects and grasps").
  Holders expose <holder>_slot_<i> sites where a held object's origin goes.

  Collision bits: objects contype 4, conaffinity 7 (world, robot, objects; not the human,
  whose hands carry objects kinematically).
-->
<mujoco model="hoi_assist_objects">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0020833333333333333" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <default>
    <default class="object">
      <geom contype="4" conaffinity="7" condim="4" friction="0.9 0.02 0.0002" group="3"
            solref="0.004 1" solimp="0.95 0.99 0.001"/>
      <site group="4" size="0.005"/>
      <default class="object_decor">
        <geom contype="0" conaffinity="0" mass="0"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="mug_ceramic" rgba="0.93 0.93 0.90 1"/>
    <material name="mug_stripe" rgba="0.15 0.35 0.75 1"/>
    <material name="coffee" rgba="0.30 0.18 0.10 1"/>
    <material name="can_red" rgba="0.80 0.08 0.10 1"/>
    <material name="aluminium" rgba="0.75 0.76 0.78 1"/>
    <material name="biscuit_orange" rgba="0.92 0.55 0.15 1"/>
    <material name="biscuit_label" rgba="0.55 0.25 0.10 1"/>
    <material name="phone_black" rgba="0.06 0.06 0.07 1"/>
    <material name="phone_screen" rgba="0.15 0.30 0.45 1"/>
    <material name="stand_grey" rgba="0.45 0.45 0.48 1"/>
    <material name="bottle_plastic" rgba="0.55 0.75 0.95 0.75"/>
    <material name="bottle_cap" rgba="0.05 0.25 0.70 1"/>
    <material name="cup_green" rgba="0.20 0.70 0.35 1"/>
    <material name="glass" rgba="0.80 0.90 0.95 0.85"/>
    <material name="tube_liquid" rgba="0.55 0.15 0.65 1"/>
    <material name="rack_yellow" rgba="0.95 0.80 0.15 1"/>
    <material name="laptop_silver" rgba="0.68 0.69 0.71 1"/>
    <material name="laptop_screen" rgba="0.10 0.12 0.18 1"/>
    <material name="notebook_cover" rgba="0.20 0.45 0.30 1"/>
    <material name="paper" rgba="0.97 0.97 0.94 1"/>
  </asset>

  <worldbody>
    <!-- Mug: 82 mm diameter, 96 mm tall, 0.30 kg; grasped by its handle (14 mm thick). -->
    <body name="mug" childclass="object">
      <freejoint name="mug_joint"/>
      <geom name="mug_body" type="cylinder" size="0.041 0.048" pos="0 0 0.048" mass="0.26" material="mug_ceramic"/>
      <geom name="mug_handle_top" type="box" size="0.015 0.007 0.005" pos="0.053 0 0.075" mass="0.012" material="mug_ceramic"/>
      <geom name="mug_handle_bottom" type="box" size="0.015 0.007 0.005" pos="0.053 0 0.025" mass="0.012" material="mug_ceramic"/>
      <geom name="mug_handle_outer" type="box" size="0.005 0.007 0.030" pos="0.064 0 0.050" mass="0.016" material="mug_ceramic"/>
      <geom name="mug_coffee" class="object_decor" type="cylinder" size="0.036 0.0008" pos="0 0 0.0962" material="coffee"/>
      <geom name="mug_stripe" class="object_decor" type="cylinder" size="0.0412 0.006" pos="0 0 0.07" material="mug_stripe"/>
      <site name="mug_grasp" pos="0.062 0 0.072" quat="0 0.7071068 0.7071068 0"/>
      <site name="mug_top" pos="0 0 0.096"/>
    </body>

    <!-- Slim can: 45 mm diameter (a 66 mm standard can exceeds the 50 mm stroke), 115 mm, 0.205 kg. -->
    <body name="can" childclass="object">
      <freejoint name="can_joint"/>
      <geom name="can_body" type="cylinder" size="0.0225 0.0575" pos="0 0 0.0575" mass="0.205" material="can_red"/>
      <geom name="can_lid" class="object_decor" type="cylinder" size="0.020 0.0008" pos="0 0 0.1152" material="aluminium"/>
      <geom name="can_band" class="object_decor" type="cylinder" size="0.0227 0.004" pos="0 0 0.005" material="aluminium"/>
      <site name="can_grasp" pos="0 0 0.088" quat="0 1 0 0"/>
      <site name="can_top" pos="0 0 0.115"/>
    </body>

    <!-- Biscuit box: 200 x 45 x 60 mm, 0.20 kg; grasped across its 45 mm depth. -->
    <body name="biscuit_box" childclass="object">
      <freejoint name="biscuit_box_joint"/>
      <geom name="biscuit_box_body" type="box" size="0.10 0.0225 0.03" pos="0 0 0.03" mass="0.20" material="biscuit_orange"/>
      <geom name="biscuit_box_label" class="object_decor" type="box" size="0.05 0.0227 0.015" pos="0 0 0.03" material="biscuit_label"/>
      <site name="biscuit_box_grasp" pos="0 0 0.045" quat="0 0.7071068 0.7071068 0"/>
    </body>

    <!-- Phone: 146 x 71 x 9 mm with case, 0.19 kg. Flat it is wider than the stroke, so it stands
         in a desk stand, tilted 15 degrees back, and is grasped across its 9 mm thickness. -->
    <body name="phone" childclass="object">
      <freejoint name="phone_joint"/>
      <geom name="phone_body" type="box" size="0.0045 0.0355 0.073" pos="0 0 0.073" mass="0.19" material="phone_black"/>
      <geom name="phone_screen" class="object_decor" type="box" size="0.0002 0.032 0.068" pos="0.0046 0 0.073" material="phone_screen"/>
      <site name="phone_grasp" pos="0 0 0.128" quat="0 1 0 0"/>
    </body>

    <!-- Phone stand: 90 x 80 mm base, 0.35 kg; holds the phone at slot 0. -->
    <body name="phone_stand" childclass="object">
      <freejoint name="phone_stand_joint"/>
      <geom name="phone_stand_base" type="box" size="0.045 0.04 0.006" pos="0 0 0.006" mass="0.28" material="stand_grey"/>
      <geom name="phone_stand_lip" type="box" size="0.004 0.035 0.006" pos="0.0105 0 0.018" mass="0.01" material="stand_grey"/>
      <geom name="phone_stand_back" type="box" size="0.003 0.03 0.05" pos="-0.0207 0 0.0595" quat="0.9914449 0 -0.1305262 0" mass="0.06" material="stand_grey"/>
      <site name="phone_stand_slot_0" pos="0 0 0.0134" quat="0.9914449 0 -0.1305262 0"/>
    </body>

    <!-- Water bottle: 64 mm body, 210 mm tall, half full, 0.28 kg; grasped by the cap/neck. -->
    <body name="bottle" childclass="object">
      <freejoint name="bottle_joint"/>
      <geom name="bottle_body" type="cylinder" size="0.032 0.075" pos="0 0 0.075" mass="0.25" material="bottle_plastic"/>
      <geom name="bottle_shoulder" type="cylinder" size="0.022 0.01" pos="0 0 0.16" mass="0.012" material="bottle_plastic"/>
      <geom name="bottle_neck" type="cylinder" size="0.0135 0.015" pos="0 0 0.185" mass="0.008" material="bottle_plastic"/>
      <geom name="bottle_cap" type="cylinder" size="0.015 0.0075" pos="0 0 0.2025" mass="0.01" material="bottle_cap"/>
      <site name="bottle_grasp" pos="0 0 0.198" quat="0 1 0 0"/>
      <site name="bottle_top" pos="0 0 0.21"/>
    </body>

    <!-- Cup: a 100 ml plastic beaker, 46 mm diameter, 65 mm tall, 0.04 kg. -->
    <body name="cup" childclass="object">
      <freejoint name="cup_joint"/>
      <geom name="cup_body" type="cylinder" size="0.023 0.0325" pos="0 0 0.0325" mass="0.04" material="cup_green"/>
      <site name="cup_grasp" pos="0 0 0.048" quat="0 1 0 0"/>
      <site name="cup_top" pos="0 0 0.065"/>
    </body>

    <!-- Test tube: 16 mm diameter, 150 mm, 0.015 kg with liquid. -->
    <body name="test_tube" childclass="object">
      <freejoint name="test_tube_joint"/>
      <geom name="test_tube_body" type="capsule" size="0.008 0.067" pos="0 0 0.075" mass="0.015" material="glass"/>
      <geom name="test_tube_liquid" class="object_decor" type="cylinder" size="0.0072 0.03" pos="0 0 0.04" material="tube_liquid"/>
      <site name="test_tube_grasp" pos="0 0 0.13" quat="0 1 0 0"/>
      <site name="test_tube_top" pos="0 0 0.15"/>
    </body>

    <!-- Test-tube rack: 160 x 45 x 78 mm, four 19 x 23 mm slots, 0.12 kg; grasped at an end post. -->
    <body name="tube_rack" childclass="object">
      <freejoint name="tube_rack_joint"/>
      <geom name="tube_rack_base" type="box" size="0.08 0.0225 0.005" pos="0 0 0.005" mass="0.05" material="rack_yellow"/>
      <geom name="tube_rack_post_1" type="box" size="0.005 0.0225 0.035" pos="0.075 0 0.045" mass="0.02" material="rack_yellow"/>
      <geom name="tube_rack_post_2" type="box" size="0.005 0.0225 0.035" pos="-0.075 0 0.045" mass="0.02" material="rack_yellow"/>
      <geom name="tube_rack_rail_1" type="box" size="0.08 0.0065 0.003" pos="0 0.016 0.077" mass="0.01" material="rack_yellow"/>
      <geom name="tube_rack_rail_2" type="box" size="0.08 0.0065 0.003" pos="0 -0.016 0.077" mass="0.01" material="rack_yellow"/>
      <geom name="tube_rack_sep_1" type="box" size="0.0035 0.0095 0.003" pos="-0.06 0 0.077" mass="0.002" material="rack_yellow"/>
      <geom name="tube_rack_sep_2" type="box" size="0.0035 0.0095 0.003" pos="-0.03 0 0.077" mass="0.002" material="rack_yellow"/>
      <geom name="tube_rack_sep_3" type="box" size="0.0035 0.0095 0.003" pos="0 0 0.077" mass="0.002" material="rack_yellow"/>
      <geom name="tube_rack_sep_4" type="box" size="0.0035 0.0095 0.003" pos="0.03 0 0.077" mass="0.002" material="rack_yellow"/>
      <geom name="tube_rack_sep_5" type="box" size="0.0035 0.0095 0.003" pos="0.06 0 0.077" mass="0.002" material="rack_yellow"/>
      <site name="tube_rack_grasp" pos="0.075 0 0.07" quat="0 0.7071068 0.7071068 0"/>
      <site name="tube_rack_slot_0" pos="-0.045 0 0.0102"/>
      <site name="tube_rack_slot_1" pos="-0.015 0 0.0102"/>
      <site name="tube_rack_slot_2" pos="0.015 0 0.0102"/>
      <site name="tube_rack_slot_3" pos="0.045 0 0.0102"/>
    </body>

    <!-- Laptop, open at 110 degrees: 320 x 220 mm, 1.4 kg (over YuMi's 0.5 kg payload: not fetchable).
         The user sits on its -x side. -->
    <body name="laptop" childclass="object">
      <freejoint name="laptop_joint"/>
      <geom name="laptop_base" type="box" size="0.16 0.11 0.009" pos="0 0 0.009" mass="1.0" material="laptop_silver"/>
      <geom name="laptop_lid" type="box" size="0.004 0.11 0.105" pos="0.196 0 0.117" quat="0.9848078 0 0.1736482 0" mass="0.4" material="laptop_silver"/>
      <geom name="laptop_screen" class="object_decor" type="box" size="0.0005 0.1 0.09" pos="0.1915 0 0.118" quat="0.9848078 0 0.1736482 0" material="laptop_screen"/>
      <geom name="laptop_keys" class="object_decor" type="box" size="0.07 0.095 0.0005" pos="0.04 0 0.0182" material="laptop_screen"/>
    </body>

    <!-- Notebook (A5), 210 x 148 x 12 mm, 0.25 kg: flat and wider than the stroke, not fetchable. -->
    <body name="notebook" childclass="object">
      <freejoint name="notebook_joint"/>
      <geom name="notebook_body" type="box" size="0.074 0.105 0.006" pos="0 0 0.006" mass="0.25" material="paper"/>
      <geom name="notebook_cover" class="object_decor" type="box" size="0.0745 0.1055 0.0008" pos="0 0 0.0115" material="notebook_cover"/>
    </body>
  </worldbody>
</mujoco>
