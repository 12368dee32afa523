<!-- Shared look of every mjland scene: fast offscreen settings, sky, materials. -->
<mujoco model="mjland_common">
  <visual>
    <!-- No shadows, no multisampling: with them llvmpipe renders RGB about 20x slower. -->
    <quality shadowsize="0" offsamples="0"/>
    <!-- Offscreen buffer large enough for 640x480 videos and 256x144 onboard images. -->
    <global offwidth="640" offheight="480" azimuth="135" elevation="-20"/>
    <!-- znear/zfar are fractions of the model extent; the ship scene is ~100 m wide. -->
    <map znear="0.005" zfar="60"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.55 0.55 0.55" specular="0.1 0.1 0.1"/>
    <rgba haze="0.75 0.82 0.9 1"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.92 0.95 1"
      width="512" height="512"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.3 0.32 0.35" rgb2="0.36 0.38 0.41"
      width="300" height="300" mark="edge" markrgb="0.45 0.47 0.5"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>
    <material name="sea" rgba="0.08 0.25 0.42 1" specular="0.3" shininess="0.6"/>
  </asset>
</mujoco>
