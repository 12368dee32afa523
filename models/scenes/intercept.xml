<!-- intercept scene: the Blocks-like arena, its target drone, and the pursuer quadrotor. -->
<mujoco model="intercept">
  <include file="../common/visual.xml"/>
  <include file="../arena/arena.xml"/>
  <include file="../quadrotor/quadrotor.xml"/>

  <visual>
    <!-- Coarser built-in meshes (MuJoCo's defaults are 28 slices, 16 stacks): columns and
         rotor discs stay round at 480x360, and llvmpipe renders each onboard frame 2-4x faster. -->
    <quality numslices="16" numstacks="8"/>
    <!-- A dimmer headlight than common/visual.xml's: the arena's sun does the shading. -->
    <headlight ambient="0.35 0.35 0.35" diffuse="0.3 0.3 0.3" specular="0.05 0.05 0.05"/>
  </visual>

  <!-- 0.01 s step, 100 per 1.0 s action (AirSim's moveByVelocity duration). implicitfast
       like the other scenes. Air at sea level (ISA) for the pursuer's drag envelope. -->
  <option timestep="0.01" integrator="implicitfast" density="1.225" viscosity="1.8e-5"
    gravity="0 0 -9.81"/>
  <!-- A fixed extent, so the clip planes (common/visual.xml: fractions of it) are 0.2 m and
       2400 m whatever the obstacle layout. -->
  <statistic extent="40" center="0 0 5"/>

  <worldbody>
    <!-- Follows the pursuer from a point high behind the start, so both drones stay in view. -->
    <camera name="follow" pos="-14 -9 10" mode="targetbody" target="quadrotor" fovy="50"/>
  </worldbody>

  <keyframe>
    <!-- Pursuer hovering at the nominal spawn, heading +x; the target 8 m ahead and 5 m up. -->
    <key name="home" qpos="-4 0 2.5 1 0 0 0" act="3.25 3.25 3.25 3.25" mpos="4 0 7.5"/>
  </keyframe>
</mujoco>
