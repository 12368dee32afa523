# ship_landing/vision with DDPG from the belly camera: the 6-DoF landing with no relative fix,
# only the 64x64 depth and colour images (10 Hz) and the IMU, altimeter and rotor thrusts.
# ship_landing_full_ddpg's recipe (DDPGfD: 50 baseline episodes in the buffer, behaviour
# cloning weight 10, scaled rewards) with a CNN torso per image in the actor and in the
# critic: three convolutions of 16, 32 and 32 channels to a 4x4x32 map of each image. Depth
# enters in units of 20 m, colour in units of 255. The demonstrations are the vision
# baseline's (the deck finder feeding the PID), which lands about a third of its episodes.
# One frame holds no velocity relative to the deck, which the baseline gets by differencing
# frames: each input is a stack of its last 2 observations (env.frame_stack; depth (64, 64, 2),
# colour (64, 64, 6)), and actions are held 0.1 s, the camera's period, so the two frames of a
# stack are always 0.1 s apart (at 0.04 s most stacks would hold one frame twice). A
# transition (both steps' stacks, depth as float16) takes 82 kB, so the buffer keeps 60k (4.9 GB).
# Not shipped. Earlier, with one frame and 0.04 s actions: 0 % at 200k frames (every
# evaluation at 0 %; the flights crash or leave the arena though the cloning loss fell to
# 0.07). With the stack, seed 1073741824: 0 % at 25k, 50k, 75k and 100k frames (70 min here;
# evaluation flights end after 3-14 s on average, crashed or out of bounds). Behaviour cloning
# alone on that run's 12.8k demonstration transitions (3000 updates of this actor, squared
# error 0.011 to the baseline's actions) landed 0 of 20 (11 crashed, 9 out of bounds): the
# image policy does not follow the baseline closely enough to keep the deck in view, so the
# missing velocity was not the only thing in the way.
algorithm: ddpg
env:
  task: ship_landing/vision
  num_envs: 32
  task_kwargs: {reward: scaled}
  environment_kwargs: {control_timestep: 0.1}
  frame_stack: 2
collector:
  frames_per_batch: 1024
  total_frames: 24576
  init_random_frames: 0     # the DAgger actor flies from the first frame
replay_buffer:
  size: 60000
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
exploration:
  sigma: 0.05
  sigma_end: 0.02
  annealing_frames: 24576
demonstrations:
  expert: teacher           # the full task's PID on the true state flies the demonstrations
  episodes: 50              # teacher episodes kept in the buffer (DDPGfD)
  bc_weight: 10.0           # behaviour cloning on them
  dagger_rounds: 12         # DAgger from the teacher before any collection
  dagger_episodes: 20
  dagger_updates: 1500
optim:
  updates_per_batch: 32
eval:
  interval: 8192
logger:
  checkpoint_interval: 8192
