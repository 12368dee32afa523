<!-- ship_landing scene: open sea, the ship with its helideck, and the quadrotor above it. -->
<mujoco model="ship_landing">
  <include file="../common/visual.xml"/>
  <include file="../ship_deck/ship_deck.xml"/>
  <include file="../quadrotor/quadrotor.xml"/>

  <!-- 0.01 s step, two per 0.02 s control step. implicitfast integrates the servos' damping
       implicitly. Air at sea level (ISA); wind is set per episode by the task. -->
  <option timestep="0.01" integrator="implicitfast" density="1.225" viscosity="1.8e-5"
    gravity="0 0 -9.81"/>

  <worldbody>
    <light name="sun" pos="0 0 60" dir="0.3 0.2 -1" directional="true" diffuse="0.6 0.6 0.6"/>
    <!-- The sea surface is scenery only: a vehicle that reaches it is classified by the task. -->
    <geom name="sea" type="plane" size="300 300 0.1" material="sea" contype="0" conaffinity="0"/>
    <camera name="fixed" pos="-22 -22 20" xyaxes="0.7071 -0.7071 0 0.38 0.38 0.84" fovy="45"/>
    <camera name="side" pos="0 -30 12" xyaxes="1 0 0 0 0.26 0.97" fovy="50"/>
  </worldbody>

  <keyframe>
    <!-- Vehicle at rest 15 m above the mean deck, deck level; act = hover thrust per rotor. -->
    <key name="home" qpos="0 0 0  0 0 20.115 1 0 0 0" act="3.25 3.25 3.25 3.25"/>
  </keyframe>
</mujoco>
