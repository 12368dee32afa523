<!-- mjland quadrotor: a 1.325 kg X-frame multirotor (robot only; scenes add the world).
     Parameters and their sources: README.md beside this file. -->
<mujoco model="quadrotor">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="quadrotor">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" mass="0"/>
      </default>
      <default class="collision">
        <!-- Landing gear contacts: condim 3 with high friction so a touchdown does not skid. -->
        <geom group="3" condim="3" friction="1.0 0.005 0.0001" solref="0.01 1" mass="0"/>
      </default>
      <default class="rotor">
        <!-- Thrust along the rotor site's +z; first-order motor lag tau = 0.03 s (dynprm).
             gear[5] is the yaw reaction torque per newton of thrust (Skydio X2: 0.0201 N m/N). -->
        <general dyntype="filter" dynprm="0.03" gaintype="fixed" gainprm="1" biastype="none"
          ctrlrange="0 13"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="airframe" rgba="0.15 0.15 0.17 1"/>
    <material name="rotor_cw" rgba="0.85 0.35 0.1 0.8"/>
    <material name="rotor_ccw" rgba="0.1 0.45 0.85 0.8"/>
    <material name="gear" rgba="0.3 0.3 0.3 1"/>
  </asset>

  <worldbody>
    <body name="quadrotor" pos="0 0 1" childclass="quadrotor">
      <freejoint name="root"/>
      <!-- All mass on one rigid body (rotors, arms and gear are massless geoms):
           Skydio X2 mass, principal inertia of a 1.3 kg X-frame (README). -->
      <inertial pos="0 0 0" mass="1.325" diaginertia="0.0166 0.0166 0.0293"/>

      <!-- Airframe. -->
      <geom name="fuselage" class="visual" type="box" size="0.07 0.045 0.025" material="airframe"/>
      <geom name="canopy" class="visual" type="ellipsoid" size="0.06 0.04 0.02" pos="0.01 0 0.025"
        material="airframe"/>
      <geom name="arm_front_left" class="visual" type="capsule" size="0.01"
        fromto="0 0 0 0.156 0.156 0" material="airframe"/>
      <geom name="arm_front_right" class="visual" type="capsule" size="0.01"
        fromto="0 0 0 0.156 -0.156 0" material="airframe"/>
      <geom name="arm_rear_right" class="visual" type="capsule" size="0.01"
        fromto="0 0 0 -0.156 -0.156 0" material="airframe"/>
      <geom name="arm_rear_left" class="visual" type="capsule" size="0.01"
        fromto="0 0 0 -0.156 0.156 0" material="airframe"/>
      <!-- Rotor discs: orange spins clockwise, blue counter-clockwise (seen from above). -->
      <geom name="prop_front_left" class="visual" type="cylinder" size="0.11 0.004"
        pos="0.156 0.156 0.03" material="rotor_cw"/>
      <geom name="prop_front_right" class="visual" type="cylinder" size="0.11 0.004"
        pos="0.156 -0.156 0.03" material="rotor_ccw"/>
      <geom name="prop_rear_right" class="visual" type="cylinder" size="0.11 0.004"
        pos="-0.156 -0.156 0.03" material="rotor_cw"/>
      <geom name="prop_rear_left" class="visual" type="cylinder" size="0.11 0.004"
        pos="-0.156 0.156 0.03" material="rotor_ccw"/>
      <!-- Landing gear: four struts ending in spherical feet 0.115 m below the centre of mass. -->
      <geom name="strut_front_left" class="visual" type="capsule" size="0.006"
        fromto="0.06 0.06 -0.02 0.12 0.12 -0.1" material="gear"/>
      <geom name="strut_front_right" class="visual" type="capsule" size="0.006"
        fromto="0.06 -0.06 -0.02 0.12 -0.12 -0.1" material="gear"/>
      <geom name="strut_rear_right" class="visual" type="capsule" size="0.006"
        fromto="-0.06 -0.06 -0.02 -0.12 -0.12 -0.1" material="gear"/>
      <geom name="strut_rear_left" class="visual" type="capsule" size="0.006"
        fromto="-0.06 0.06 -0.02 -0.12 0.12 -0.1" material="gear"/>
      <geom name="foot_front_left" class="collision" type="sphere" size="0.015" pos="0.12 0.12 -0.1"/>
      <geom name="foot_front_right" class="collision" type="sphere" size="0.015"
        pos="0.12 -0.12 -0.1"/>
      <geom name="foot_rear_right" class="collision" type="sphere" size="0.015"
        pos="-0.12 -0.12 -0.1"/>
      <geom name="foot_rear_left" class="collision" type="sphere" size="0.015" pos="-0.12 0.12 -0.1"/>
      <!-- The rest of the airframe collides too, so a tumbling vehicle hits the deck with its arms. -->
      <geom name="frame_collision" class="collision" type="box" size="0.17 0.17 0.03"/>
      <!-- Aerodynamic envelope for MuJoCo's ellipsoid fluid model (drag and wind); not drawn. -->
      <geom name="drag_envelope" class="visual" type="ellipsoid" size="0.2 0.2 0.04" group="4"
        rgba="0 0 0 0" fluidshape="ellipsoid"/>

      <site name="imu" pos="0 0 0" size="0.01" group="5"/>
      <!-- LiDAR altimeter: a ray along the site's +z, pointing down. -->
      <site name="altimeter" pos="0 0 -0.03" zaxis="0 0 -1" size="0.01" group="5"/>
      <site name="thrust_front_left" pos="0.156 0.156 0.03" size="0.01" group="5"/>
      <site name="thrust_front_right" pos="0.156 -0.156 0.03" size="0.01" group="5"/>
      <site name="thrust_rear_right" pos="-0.156 -0.156 0.03" size="0.01" group="5"/>
      <site name="thrust_rear_left" pos="-0.156 0.156 0.03" size="0.01" group="5"/>
      <!-- Touch volumes: a foot's contact force lands in its sphere, anything else in the frame box. -->
      <site name="touch_front_left" type="sphere" size="0.03" pos="0.12 0.12 -0.1" group="5"/>
      <site name="touch_front_right" type="sphere" size="0.03" pos="0.12 -0.12 -0.1" group="5"/>
      <site name="touch_rear_right" type="sphere" size="0.03" pos="-0.12 -0.12 -0.1" group="5"/>
      <site name="touch_rear_left" type="sphere" size="0.03" pos="-0.12 0.12 -0.1" group="5"/>
      <site name="touch_frame" type="box" size="0.2 0.2 0.06" group="5"/>

      <!-- Chase camera: follows the vehicle's position, keeps a world-fixed orientation. -->
      <camera name="chase" mode="track" pos="3 -3 2.5" xyaxes="0.707 0.707 0 -0.357 0.357 0.857" fovy="55"/>
      <!-- Onboard cameras: forward (AirSim's default 90 deg FOV) and belly-down. -->
      <camera name="fpv" pos="0.09 0 0" xyaxes="0 -1 0 0 0 1" fovy="90"/>
      <camera name="belly" pos="0 0 -0.03" xyaxes="0 -1 0 1 0 0" fovy="90"/>
    </body>
  </worldbody>

  <actuator>
    <!-- Front-left and rear-right spin clockwise (reaction torque +z); the other diagonal
         counter-clockwise (-z). More thrust on the clockwise pair yaws the body left (+yaw). -->
    <general name="thrust_front_left" class="rotor" site="thrust_front_left" gear="0 0 1 0 0 0.0201"/>
    <general name="thrust_front_right" class="rotor" site="thrust_front_right"
      gear="0 0 1 0 0 -0.0201"/>
    <general name="thrust_rear_right" class="rotor" site="thrust_rear_right" gear="0 0 1 0 0 0.0201"/>
    <general name="thrust_rear_left" class="rotor" site="thrust_rear_left" gear="0 0 1 0 0 -0.0201"/>
  </actuator>

  <sensor>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="accelerometer" site="imu"/>
    <framequat name="orientation" objtype="site" objname="imu"/>
    <!-- Ground-truth kinematics (what a GNSS/INS estimator provides; baselines use them). -->
    <framepos name="position" objtype="site" objname="imu"/>
    <framelinvel name="linear_velocity" objtype="site" objname="imu"/>
    <!-- 40 m cutoff: beyond it the altimeter reads -1 (no return). -->
    <rangefinder name="altimeter" site="altimeter" cutoff="40"/>
    <touch name="touch_front_left" site="touch_front_left"/>
    <touch name="touch_front_right" site="touch_front_right"/>
    <touch name="touch_rear_right" site="touch_rear_right"/>
    <touch name="touch_rear_left" site="touch_rear_left"/>
    <touch name="touch_frame" site="touch_frame"/>
    <framepos name="foot_front_left" objtype="geom" objname="foot_front_left"/>
    <framepos name="foot_front_right" objtype="geom" objname="foot_front_right"/>
    <framepos name="foot_rear_right" objtype="geom" objname="foot_rear_right"/>
    <framepos name="foot_rear_left" objtype="geom" objname="foot_rear_left"/>
  </sensor>
</mujoco>
