# ship_landing/vision with DDPG from the belly camera: the 6-DoF landing with no relative fix,
# only the 64x64 depth and colour images (10 Hz) and the IMU, altimeter and rotor thrusts.
# ship_landing_full_ddpg's recipe (DDPGfD: 50 baseline episodes in the buffer, behaviour
# cloning weight 10, actions held 0.04 s, scaled rewards) with a CNN torso per image in the
# actor and in the critic: three convolutions of 16, 32 and 32 channels to a 4x4x32 map of
# each image. Depth enters in units of 20 m, colour in units of 255. The demonstrations are
# the vision baseline's (the deck finder feeding the PID), which lands about a third of its
# episodes. On a CPU core one update of the four torsos at batch 128 costs about 0.13 s, so
# 16 updates per 1024 frames (the full recipe: 64 at batch 256). A depth and a colour image
# take 28 kB a step as float32 depth; stored as float16 (1 cm at 20 m), a transition of both
# steps takes 41 kB, so the buffer keeps 100k transitions (4.1 GB; the full recipe 500k).
# Not shipped: one seed (with float32 depth in the buffer) reached 0 % at 200k frames (30 min here; every evaluation at 0 %,
# its flights crash or leave the arena though the cloning loss fell to 0.07). A single frame
# holds no velocity relative to the deck, which the baseline gets by differencing frames:
# stacked frames or a recurrent torso are the next thing to try.
algorithm: ddpg
env:
  task: ship_landing/vision
  num_envs: 32
  task_kwargs: {reward: scaled}
  environment_kwargs: {control_timestep: 0.04}
collector:
  total_frames: 200000
replay_buffer:
  size: 100000
  batch_size: 128
  image_dtype: float16
network:
  cnn_channels: [16, 32, 32]
  actor_hidden: [400, 300]
  critic_hidden: [400, 300]
  input_scales:
    relative_height: 0.07
    acceleration: 0.1
    depth: 0.05
    rgb: 0.00392156862745098
demonstrations:
  episodes: 50              # baseline episodes kept in the buffer (DDPGfD)
  bc_weight: 10.0           # behaviour cloning on them
optim:
  updates_per_batch: 16
