<!-- mjland arena: an AirSim "Blocks"-like obstacle course for drone interception (ENU, z up).
     Floor, boundary walls, a pool of box and column obstacles that the task lays out per
     episode, the geofence volume (drawn, never collides) and the target drone (a mocap body the
     task flies). The pursuer is not in this file: the scene adds it.
     Dimensions, parameters and sources: README.md beside this file. -->
<mujoco model="arena">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="arena">
      <!-- Everything that collides: obstacles, walls, floor (group 0, seen by onboard cameras). -->
      <default class="obstacle">
        <geom group="0" condim="3" friction="0.8 0.005 0.0001"/>
      </default>
      <!-- The geofence is virtual: drawn for overview cameras (group 1, which onboard cameras
           and range rays leave out), never colliding. -->
      <default class="geofence">
        <geom type="capsule" size="0.04" group="1" contype="0" conaffinity="0" mass="0"
          material="arena_geofence"/>
      </default>
      <!-- The target drone: seen by every camera and by the segmentation-based detector, but
           visual only (the task declares it caught at 1 m, long before any contact). -->
      <default class="target_visual">
        <geom group="0" contype="0" conaffinity="0" mass="0"/>
      </default>
    </default>
  </default>

  <asset>
    <texture name="arena_floor" type="2d" builtin="checker" rgb1="0.46 0.48 0.46"
      rgb2="0.52 0.54 0.52" width="256" height="256" mark="edge" markrgb="0.62 0.63 0.6"/>
    <!-- texuniform: one texture (2 x 2 checker cells) per 4 m, so cells read as 2 m tiles. -->
    <material name="arena_floor" texture="arena_floor" texrepeat="0.25 0.25" texuniform="true"/>
    <material name="arena_wall" rgba="0.56 0.6 0.66 1"/>
    <material name="arena_block_light" rgba="0.9 0.89 0.86 1"/>
    <material name="arena_block_sand" rgba="0.82 0.70 0.50 1"/>
    <material name="arena_block_slate" rgba="0.42 0.50 0.62 1"/>
    <material name="arena_block_green" rgba="0.45 0.60 0.45 1"/>
    <material name="arena_block_brick" rgba="0.72 0.42 0.33 1"/>
    <material name="arena_column" rgba="0.66 0.66 0.70 1"/>
    <material name="arena_pad" rgba="0.95 0.8 0.1 1"/>
    <material name="arena_geofence" rgba="1.0 0.55 0.1 0.85"/>
    <material name="target_frame" rgba="0.75 0.08 0.08 1"/>
    <material name="target_arm" rgba="0.12 0.12 0.12 1"/>
    <material name="target_prop" rgba="0.25 0.25 0.25 0.9"/>
  </asset>

  <worldbody>
    <!-- Low, oblique sun so that each face of a block reads differently (no shadows: they cost
         llvmpipe 20x per frame). -->
    <light name="sun" pos="0 0 40" dir="-0.5 0.3 -0.8" directional="true" diffuse="0.7 0.7 0.68"
      castshadow="false"/>
    <!-- Rendering grid spacing 2 m (size[2]): a finer grid costs llvmpipe 5x per frame. -->
    <geom name="floor" class="obstacle" type="plane" size="30 30 2" material="arena_floor"/>
    <!-- Start pad under the nominal pursuer spawn (flush, visual only). -->
    <geom name="start_pad" class="target_visual" type="cylinder" size="0.6 0.002" pos="-4 0 0.002"
      material="arena_pad"/>

    <!-- Boundary walls: inner faces at x, y = +-20 m, 10 m tall, 5 m outside the geofence. -->
    <geom name="wall_east" class="obstacle" type="box" size="0.25 20.5 5" pos="20.25 0 5"
      material="arena_wall"/>
    <geom name="wall_west" class="obstacle" type="box" size="0.25 20.5 5" pos="-20.25 0 5"
      material="arena_wall"/>
    <geom name="wall_north" class="obstacle" type="box" size="20 0.25 5" pos="0 20.25 5"
      material="arena_wall"/>
    <geom name="wall_south" class="obstacle" type="box" size="20 0.25 5" pos="0 -20.25 5"
      material="arena_wall"/>

    <!-- Obstacle pool: one static body each, so the task can move it per episode (body_pos,
         body_quat) without touching any geom. Boxes stand on the floor (z = half height);
         columns are taller than the geofence. The positions below are the default layout;
         the task draws a new one from its RNG every episode, away from both spawns. -->
    <body name="box_0" pos="2 6 1"><geom name="box_0" class="obstacle" type="box" size="1 1 1"
      material="arena_block_light"/></body>
    <body name="box_1" pos="-8 -7 2"><geom name="box_1" class="obstacle" type="box"
      size="1.5 1 2" material="arena_block_sand"/></body>
    <body name="box_2" pos="9 -5 3"><geom name="box_2" class="obstacle" type="box"
      size="2 0.75 3" material="arena_block_slate"/></body>
    <body name="box_3" pos="-10 8 4"><geom name="box_3" class="obstacle" type="box"
      size="1.25 1.25 4" material="arena_block_light"/></body>
    <body name="box_4" pos="10 9 1.25"><geom name="box_4" class="obstacle" type="box"
      size="2.5 1.5 1.25" material="arena_block_brick"/></body>
    <body name="box_5" pos="0 -10 2.5"><geom name="box_5" class="obstacle" type="box"
      size="0.75 0.75 2.5" material="arena_block_green"/></body>
    <body name="column_0" pos="-2 -5 6"><geom name="column_0" class="obstacle" type="cylinder"
      size="0.4 6" material="arena_column"/></body>
    <body name="column_1" pos="6 3 6.5"><geom name="column_1" class="obstacle" type="cylinder"
      size="0.6 6.5" material="arena_column"/></body>
    <body name="column_2" pos="-12 -1 5"><geom name="column_2" class="obstacle" type="cylinder"
      size="0.3 5" material="arena_column"/></body>
    <body name="column_3" pos="12 -12 7"><geom name="column_3" class="obstacle" type="cylinder"
      size="0.5 7" material="arena_column"/></body>

    <!-- Geofence: x, y in [-15, 15] m, z in [1, 12] m, drawn as its twelve edges. -->
    <geom name="geofence_bottom_south" class="geofence" fromto="-15 -15 1 15 -15 1"/>
    <geom name="geofence_bottom_north" class="geofence" fromto="-15 15 1 15 15 1"/>
    <geom name="geofence_bottom_west" class="geofence" fromto="-15 -15 1 -15 15 1"/>
    <geom name="geofence_bottom_east" class="geofence" fromto="15 -15 1 15 15 1"/>
    <geom name="geofence_top_south" class="geofence" fromto="-15 -15 12 15 -15 12"/>
    <geom name="geofence_top_north" class="geofence" fromto="-15 15 12 15 15 12"/>
    <geom name="geofence_top_west" class="geofence" fromto="-15 -15 12 -15 15 12"/>
    <geom name="geofence_top_east" class="geofence" fromto="15 -15 12 15 15 12"/>
    <geom name="geofence_post_sw" class="geofence" fromto="-15 -15 1 -15 -15 12"/>
    <geom name="geofence_post_se" class="geofence" fromto="15 -15 1 15 -15 12"/>
    <geom name="geofence_post_nw" class="geofence" fromto="-15 15 1 -15 15 12"/>
    <geom name="geofence_post_ne" class="geofence" fromto="15 15 1 15 15 12"/>

    <!-- Target drone: a 0.6 m X-frame quadrotor flown kinematically by the task (mocap), like
         AirSim's second vehicle under moveByVelocity. Red, so it stands out in RGB. -->
    <body name="target" mocap="true" pos="4 0 7.5" childclass="target_visual">
      <geom name="target_frame" type="box" size="0.09 0.07 0.035" material="target_frame"/>
      <geom name="target_canopy" type="ellipsoid" size="0.07 0.05 0.03" pos="0 0 0.035"
        material="target_frame"/>
      <geom name="target_arm_front_left" type="capsule" size="0.012" fromto="0 0 0 0.15 0.15 0"
        material="target_arm"/>
      <geom name="target_arm_front_right" type="capsule" size="0.012"
        fromto="0 0 0 0.15 -0.15 0" material="target_arm"/>
      <geom name="target_arm_rear_right" type="capsule" size="0.012"
        fromto="0 0 0 -0.15 -0.15 0" material="target_arm"/>
      <geom name="target_arm_rear_left" type="capsule" size="0.012" fromto="0 0 0 -0.15 0.15 0"
        material="target_arm"/>
      <geom name="target_prop_front_left" type="cylinder" size="0.12 0.005" pos="0.15 0.15 0.02"
        material="target_prop"/>
      <geom name="target_prop_front_right" type="cylinder" size="0.12 0.005"
        pos="0.15 -0.15 0.02" material="target_prop"/>
      <geom name="target_prop_rear_right" type="cylinder" size="0.12 0.005"
        pos="-0.15 -0.15 0.02" material="target_prop"/>
      <geom name="target_prop_rear_left" type="cylinder" size="0.12 0.005" pos="-0.15 0.15 0.02"
        material="target_prop"/>
      <geom name="target_leg_left" type="capsule" size="0.008" fromto="0 0.06 -0.03 0 0.08 -0.1"
        material="target_arm"/>
      <geom name="target_leg_right" type="capsule" size="0.008"
        fromto="0 -0.06 -0.03 0 -0.08 -0.1" material="target_arm"/>
      <site name="target_centre" size="0.01" group="5"/>
    </body>

    <!-- Overview cameras (they see the geofence; onboard cameras do not). -->
    <camera name="overview" pos="-19 -19 16" xyaxes="0.707 -0.707 0 0.42 0.42 0.805" fovy="60"/>
    <camera name="top" pos="0 0 45" xyaxes="1 0 0 0 1 0" fovy="50"/>
  </worldbody>

  <sensor>
    <framepos name="target_position" objtype="site" objname="target_centre"/>
  </sensor>
</mujoco>
