<!--
  The room for hoi-assist-env: floor, walls, the human's table and chair, a kitchen counter and
  a shelf out of the human's reach, lights and the fixed cameras. Written from primitives.

  World frame: z up, floor at z = 0. The seated human faces +x at about (-0.72, 0); the table
  is centred on the origin. The counter (x 3.3..3.9) and the shelf (y 2.6..2.95) are 3.5-4.5 m
  from the human, far beyond reach.

  Surfaces on which objects are placed are box sites named surface_<name>: the site's centre
  is on the top plane and its size gives the usable half extents (x, y).
  Collision bits: static world contype 1, conaffinity 6 (collides with robot and objects).
-->
<mujoco model="hoi_assist_room">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0020833333333333333" integrator="implicitfast" cone="elliptic" impratio="10">
    <flag sleep="enable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" specular="0.05 0.05 0.05"/>
    <!-- znear / zfar are fractions of the extent below: 2 cm and 20 m. -->
    <map znear="0.002" zfar="2"/>
  </visual>

  <statistic extent="10" center="1 0 1"/>

  <default>
    <default class="furniture">
      <geom contype="1" conaffinity="6" condim="3" friction="0.8 0.01 0.0001" group="1"/>
    </default>
    <default class="decor">
      <geom contype="0" conaffinity="0" group="1"/>
    </default>
    <default class="surface">
      <site type="box" group="5" rgba="0.2 0.8 0.2 0.3"/>
    </default>
  </default>

  <asset>
    <texture name="floor_tex" type="2d" builtin="checker" rgb1="0.62 0.60 0.56"
             rgb2="0.56 0.54 0.50" width="256" height="256"/>
    <material name="floor" texture="floor_tex" texrepeat="12 12" reflectance="0"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.78 0.82 0.86" rgb2="0.52 0.56 0.60" width="64" height="384"/>
    <material name="wall" rgba="0.90 0.89 0.86 1"/>
    <material name="wood" rgba="0.62 0.45 0.30 1"/>
    <material name="wood_dark" rgba="0.42 0.30 0.20 1"/>
    <material name="metal" rgba="0.55 0.56 0.58 1"/>
    <material name="counter_top" rgba="0.80 0.80 0.78 1"/>
    <material name="counter_body" rgba="0.35 0.45 0.55 1"/>
    <material name="chair" rgba="0.20 0.22 0.25 1"/>
    <material name="tripod" rgba="0.10 0.10 0.10 1"/>
  </asset>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 4" dir="0.3 0.2 -1" castshadow="false"
           diffuse="0.55 0.55 0.55" specular="0.1 0.1 0.1"/>
    <geom name="floor" type="plane" size="3.5 3.5 0.05" pos="1.0 0 0" material="floor"
          class="furniture"/>

    <!-- Walls: 2.4 m high, 0.1 m thick, room interior x -2.5..4.5, y -3.0..3.0. -->
    <geom name="wall_back" class="furniture" type="box" size="0.05 3.05 1.2" pos="-2.55 0 1.2" material="wall"/>
    <geom name="wall_front" class="furniture" type="box" size="0.05 3.05 1.2" pos="4.55 0 1.2" material="wall"/>
    <geom name="wall_left" class="furniture" type="box" size="3.55 0.05 1.2" pos="1.0 3.05 1.2" material="wall"/>
    <geom name="wall_right" class="furniture" type="box" size="3.55 0.05 1.2" pos="1.0 -3.05 1.2" material="wall"/>

    <!-- The human's table: 0.70 (x) x 1.00 (y) m, top at 0.74 m. -->
    <body name="table">
      <geom name="table_top" class="furniture" type="box" size="0.35 0.5 0.015" pos="0 0 0.725" material="wood"/>
      <geom name="table_leg_1" class="furniture" type="box" size="0.02 0.02 0.355" pos="0.31 0.46 0.355" material="wood_dark"/>
      <geom name="table_leg_2" class="furniture" type="box" size="0.02 0.02 0.355" pos="0.31 -0.46 0.355" material="wood_dark"/>
      <geom name="table_leg_3" class="furniture" type="box" size="0.02 0.02 0.355" pos="-0.31 0.46 0.355" material="wood_dark"/>
      <geom name="table_leg_4" class="furniture" type="box" size="0.02 0.02 0.355" pos="-0.31 -0.46 0.355" material="wood_dark"/>
      <site name="surface_table" class="surface" pos="0 0 0.74" size="0.33 0.48 0.001"/>
      <!-- Where a seated human reaches without standing: the near part of the table. -->
      <site name="reach_zone" class="surface" pos="-0.175 0 0.74" size="0.155 0.42 0.001"
            rgba="0.9 0.6 0.1 0.25"/>
    </body>

    <!-- The human's chair: seat top at 0.46 m. -->
    <body name="chair">
      <geom name="chair_seat" class="furniture" type="box" size="0.22 0.22 0.02" pos="-0.76 0 0.44" material="chair"/>
      <geom name="chair_back" class="furniture" type="box" size="0.02 0.21 0.22" pos="-0.99 0 0.72" quat="0.9961947 0 -0.0871557 0" material="chair"/>
      <geom name="chair_leg_1" class="furniture" type="cylinder" size="0.015 0.21" pos="-0.57 0.19 0.21" material="metal"/>
      <geom name="chair_leg_2" class="furniture" type="cylinder" size="0.015 0.21" pos="-0.57 -0.19 0.21" material="metal"/>
      <geom name="chair_leg_3" class="furniture" type="cylinder" size="0.015 0.21" pos="-0.95 0.19 0.21" material="metal"/>
      <geom name="chair_leg_4" class="furniture" type="cylinder" size="0.015 0.21" pos="-0.95 -0.19 0.21" material="metal"/>
    </body>

    <!-- Kitchen counter along the front wall: 0.60 x 1.40 m, top at 0.90 m. -->
    <body name="counter">
      <geom name="counter_body" class="furniture" type="box" size="0.28 0.70 0.43" pos="3.62 -0.9 0.43" material="counter_body"/>
      <geom name="counter_top" class="furniture" type="box" size="0.30 0.70 0.02" pos="3.60 -0.9 0.88" material="counter_top"/>
      <site name="surface_counter" class="surface" pos="3.56 -0.9 0.90" size="0.22 0.64 0.001"/>
    </body>

    <!-- Open shelf against the left wall: 1.00 x 0.35 m, boards at 0.75 and 1.10 m. -->
    <body name="shelf">
      <geom name="shelf_side_1" class="furniture" type="box" size="0.015 0.175 0.70" pos="1.585 2.825 0.70" material="wood_dark"/>
      <geom name="shelf_side_2" class="furniture" type="box" size="0.015 0.175 0.70" pos="2.615 2.825 0.70" material="wood_dark"/>
      <geom name="shelf_back" class="furniture" type="box" size="0.53 0.01 0.70" pos="2.1 2.99 0.70" material="wood_dark"/>
      <geom name="shelf_board_low" class="furniture" type="box" size="0.50 0.175 0.015" pos="2.1 2.825 0.735" material="wood"/>
      <geom name="shelf_board_high" class="furniture" type="box" size="0.50 0.175 0.015" pos="2.1 2.825 1.085" material="wood"/>
      <geom name="shelf_board_top" class="furniture" type="box" size="0.53 0.175 0.015" pos="2.1 2.825 1.415" material="wood"/>
      <geom name="shelf_kick" class="furniture" type="box" size="0.50 0.175 0.05" pos="2.1 2.825 0.05" material="wood_dark"/>
      <site name="surface_shelf_low" class="surface" pos="2.1 2.80 0.75" size="0.46 0.13 0.001"/>
      <site name="surface_shelf_high" class="surface" pos="2.1 2.80 1.10" size="0.46 0.13 0.001"/>
    </body>

    <!-- Observer RGB-D camera (the dataset camera) on a tripod across the table. -->
    <body name="observer_tripod">
      <geom name="tripod_pole" class="furniture" type="cylinder" size="0.015 0.79" pos="1.3 0.47 0.79" material="tripod"/>
      <geom name="tripod_foot" class="furniture" type="cylinder" size="0.18 0.01" pos="1.3 0.47 0.01" material="tripod"/>
      <geom name="observer_housing" class="decor" type="box" size="0.03 0.09 0.02" pos="1.28 0.46 1.60" material="tripod"/>
      <camera name="observer" pos="1.25 0.45 1.60" xyaxes="-0.24254 0.97014 0 -0.35097 -0.08774 0.93227" fovy="50"/>
    </body>

    <!-- Overview camera high in a corner, for videos. -->
    <camera name="overview" pos="4.2 -2.6 2.2" xyaxes="0.64018 0.76822 0 -0.24823 0.20685 0.94636" fovy="62"/>
  </worldbody>
</mujoco>
