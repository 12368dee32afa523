<!-- mjland landing pad: a 2 m x 2 m pad on a cart that slides along a rail (x axis), driven by a
     velocity servo. Robot-only file: the scene adds the ground and the rocket. The task sets the
     servo's reference (+-pad speed) every physics step and reverses it at the ends of the track.
     Parameters and sources: README.md. -->
<mujoco model="landing_pad">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="landing_pad">
      <default class="pad_visual">
        <geom contype="0" conaffinity="0" group="2" mass="0"/>
      </default>
      <default class="pad_collision">
        <!-- Collides with the rocket only (the rocket's contype is 2). -->
        <geom group="3" contype="1" conaffinity="2" condim="3" friction="1.0 0.005 0.0001"
          mass="0"/>
      </default>
      <!-- Velocity servo: kv / m = 50 /s, a 0.02 s time constant on the 100 kg cart; the
           implicitfast integrator keeps it stable at 0.01 s steps. -->
      <default class="pad_drive">
        <velocity kv="5000" ctrlrange="-5 5"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="pad_deck" rgba="0.22 0.23 0.25 1"/>
    <material name="pad_cart" rgba="0.85 0.55 0.1 1"/>
    <material name="pad_marking" rgba="0.95 0.95 0.9 1"/>
    <material name="pad_target" rgba="0.95 0.8 0.1 1"/>
    <material name="rail" rgba="0.45 0.45 0.48 1"/>
  </asset>

  <worldbody>
    <!-- Rail: the pad centre travels between -5 and +5 m (the task's track ends). -->
    <geom name="rail_left" class="pad_visual" type="box" size="6.5 0.03 0.03" pos="0 0.6 0.03"
      material="rail"/>
    <geom name="rail_right" class="pad_visual" type="box" size="6.5 0.03 0.03" pos="0 -0.6 0.03"
      material="rail"/>
    <geom name="stop_plus" class="pad_visual" type="box" size="0.05 0.8 0.12" pos="6.55 0 0.12"
      material="pad_cart"/>
    <geom name="stop_minus" class="pad_visual" type="box" size="0.05 0.8 0.12" pos="-6.55 0 0.12"
      material="pad_cart"/>

    <body name="pad" pos="0 0 0" childclass="landing_pad">
      <joint name="pad_slide" type="slide" axis="1 0 0"/>
      <!-- A heavy cart, so a 1.5 kg rocket landing on it barely disturbs the servo. -->
      <inertial pos="0 0 0.1" mass="100" diaginertia="40 40 60"/>
      <!-- Deck: top surface 0.2 m above the ground; the collision box and its drawn twin. -->
      <geom name="pad_deck" class="pad_collision" type="box" size="1 1 0.03" pos="0 0 0.17"/>
      <geom name="pad_deck_visual" class="pad_visual" type="box" size="1 1 0.03" pos="0 0 0.17"
        material="pad_deck"/>
      <geom name="pad_cart" class="pad_visual" type="box" size="0.9 0.7 0.05" pos="0 0 0.09"
        material="pad_cart"/>
      <!-- Markings, flush with the deck: the yellow circle is the 0.5 m landing tolerance. -->
      <geom name="target_ring" class="pad_visual" type="cylinder" size="0.5 0.0005"
        pos="0 0 0.2005" material="pad_target"/>
      <geom name="target_ring_inner" class="pad_visual" type="cylinder" size="0.44 0.0006"
        pos="0 0 0.2006" material="pad_deck"/>
      <geom name="cross_x" class="pad_visual" type="box" size="0.25 0.03 0.0007" pos="0 0 0.2007"
        material="pad_marking"/>
      <geom name="cross_y" class="pad_visual" type="box" size="0.03 0.25 0.0007" pos="0 0 0.2007"
        material="pad_marking"/>
      <site name="pad_centre" pos="0 0 0.2" size="0.03" group="5"/>
      <camera name="pad_view" pos="0 -3.5 1" xyaxes="1 0 0 0 0.5 0.87" fovy="70"/>
    </body>
  </worldbody>

  <actuator>
    <velocity name="pad_drive" class="pad_drive" joint="pad_slide"/>
  </actuator>

  <sensor>
    <framepos name="pad_position" objtype="site" objname="pad_centre"/>
    <framelinvel name="pad_velocity" objtype="site" objname="pad_centre"/>
  </sensor>
</mujoco>
