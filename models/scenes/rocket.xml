<!-- rocket scene: flat ground, the landing pad on its rail, and the rocket 15 m above it. -->
<mujoco model="rocket">
  <include file="../common/visual.xml"/>
  <include file="../rocket/rocket.xml"/>
  <include file="../rocket/landing_pad.xml"/>

  <!-- 0.01 s step, two per 0.02 s control step. implicitfast integrates the servos' and the
       drag's damping implicitly. g = 9.8 m/s^2 (the rocket paper's). No MuJoCo fluid model:
       the rocket's drag actuators apply the paper's linear drag, 0.15 N per m/s (README). -->
  <option timestep="0.01" integrator="implicitfast" gravity="0 0 -9.8"/>

  <worldbody>
    <light name="sun" pos="0 0 40" dir="0.2 0.3 -1" directional="true" diffuse="0.6 0.6 0.6"/>
    <!-- The ground collides with the rocket (a touchdown off the pad is a crash). -->
    <geom name="ground" type="plane" size="40 40 0.1" material="grid" contype="1"
      conaffinity="2" condim="3" friction="1.0 0.005 0.0001"/>
    <!-- Side view of the whole descent: the track and 0-20 m of altitude, looking along +y,
         5 deg down. -->
    <camera name="fixed" pos="0 -25 8" xyaxes="1 0 0 0 0.087 0.996" fovy="50"/>
    <!-- Follows the rocket from a fixed point beside the track. -->
    <camera name="spotter" pos="-6 -14 3" mode="targetbody" target="rocket" fovy="40"/>
  </worldbody>

  <keyframe>
    <!-- Rocket upright, gear 15 m above the pad deck (CoM at 15 + 0.64 + 0.2 m), 3 m to the
         side, falling at 2 m/s; the pad moving at +0.6 m/s (docs/domains.md). -->
    <key name="home" qpos="3 0 15.84 1 0 0 0  0 0  0" qvel="0 0 -2 0 0 0  0 0  0.6"
      ctrl="0  0 0  0 0 0  0 0 0  0.6"/>
  </keyframe>
</mujoco>
