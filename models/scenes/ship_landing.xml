<!-- ship_landing scene: open sea, the ship with its helideck, and the quadrotor above it. -->
<mujoco model="ship_landing">
  <include file="../common/visual.xml"/>
  <include file="../ship_deck/ship_deck.xml"/>
  <include file="../quadrotor/quadrotor.xml"/>

  <!-- 0.01 s step, two per 0.02 s control step. implicitfast integrates the servos' damping
       implicitly. Air at sea level (ISA); wind is set per episode by the task. -->
  <option timestep="0.01" integrator="implicitfast" density="1.225" viscosity="1.8e-5"
    gravity="0 0 -9.81"/>

  <!-- The scene's size as the renderer's clipping planes see it (znear, zfar are fractions of
       it, models/common/visual.xml): the ship, not the sea reaching the horizon. -->
  <statistic extent="85" center="12 0 0"/>

  <asset>
    <!-- The cameras' sea: flecks of foam on blue, so the moving surface shows its waves. -->
    <texture name="sea_waves" type="2d" builtin="flat" rgb1="0.08 0.25 0.42" width="256"
      height="256" mark="random" random="0.02" markrgb="0.6 0.7 0.8"/>
    <material name="sea_waves" texture="sea_waves" texrepeat="0.05 0.05" texuniform="true"
      specular="0.5" shininess="0.8"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 60" dir="0.3 0.2 -1" directional="true" diffuse="0.6 0.6 0.6"/>
    <!-- The sea surface the vehicle's altimeter sees: flat, at sea level, drawn by no camera
         (group 3). A vehicle that reaches sea level is classified by the task. -->
    <geom name="sea" type="plane" size="300 300 0.1" material="sea" contype="0" conaffinity="0"
      group="3"/>
    <!-- The sea cameras see: strips across the waves near the ship, which the task lays on the
         waves of each rendered frame (tasks/ship_landing/scenery.py adds and moves them), and
         calm sea beyond them to the horizon. At rest their tops lie 0.5 m under the altimeter's
         plane, so no ray of the physics ever meets them first. The calm sea is four thin boxes,
         not planes: drawn by llvmpipe, each plane cost about 1 ms a depth frame and 4 ms a
         colour frame whatever the image size or grid spacing (measured at 64x64: the belly
         camera's frames took 10.5 and 24 ms with planes, 6 and 9 ms with these boxes). -->
    <geom name="sea_north" type="box" size="6000 1500 0.05" pos="0 4500 -0.55" material="sea_waves"
      contype="0" conaffinity="0"/>
    <geom name="sea_south" type="box" size="6000 1500 0.05" pos="0 -4500 -0.55" material="sea_waves"
      contype="0" conaffinity="0"/>
    <geom name="sea_east" type="box" size="2850 3000 0.05" pos="3150 0 -0.55" material="sea_waves"
      contype="0" conaffinity="0"/>
    <geom name="sea_west" type="box" size="2850 3000 0.05" pos="-3150 0 -0.55" material="sea_waves"
      contype="0" conaffinity="0"/>
    <camera name="fixed" pos="-22 -22 20" xyaxes="0.7071 -0.7071 0 0.38 0.38 0.84" fovy="45"/>
    <camera name="side" pos="0 -30 12" xyaxes="1 0 0 0 0.26 0.97" fovy="50"/>
    <!-- The ship at sea from its port quarter, the approach above the helideck in view. -->
    <camera name="ship_quarter" mode="targetbody" target="ship" pos="-55 -45 20" fovy="45"/>
  </worldbody>

  <keyframe>
    <!-- Vehicle at rest 15 m above the mean deck, deck level; act = hover thrust per rotor. -->
    <key name="home" qpos="0 0 0  0 0 20.115 1 0 0 0" act="3.25 3.25 3.25 3.25"/>
  </keyframe>
</mujoco>
