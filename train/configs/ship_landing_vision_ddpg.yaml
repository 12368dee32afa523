# ship_landing/vision with DDPG from the belly camera: the 6-DoF landing with no relative fix,
# only the 64x64 depth and colour images (10 Hz) and the IMU, altimeter and rotor thrusts. A
# CNN torso per image in the actor and in the critic (three convolutions of 16, 32 and 32
# channels to a 4x4x32 map of each image); depth enters in units of 20 m, colour of 255. Each
# input is a stack of its last 2 observations (env.frame_stack; depth (64, 64, 2), colour
# (64, 64, 6)) with actions held 0.1 s, the camera's period, so that the two frames of a stack
# are 0.1 s apart: one frame holds no velocity relative to the deck.
# The actor first learns by DAgger from the task's teacher (the full task's PID on the true
# relative state, within the vision baseline's gentle limits; `--policy teacher`): 14 rounds
# of 20 flights, the first flown by the teacher, the others by the actor, every state labelled
# with the teacher's action and the actor fitted to all labels so far (2000 Adam steps at 3e-4
# a round, about 90k labels at the end). Then DDPGfD for 24,576 frames: 50 teacher flights in
# the buffer, behaviour cloning weight 10, scaled rewards, 32 updates per 1024 frames, no
# random frames, Gaussian noise 0.05 -> 0.02. A transition (both steps' stacks, depth as
# float16) takes 82 kB; the 32,768-transition buffer holds every frame and demonstration.
# Shipped (seeds 1073741825-27, 31-33 min each beside another run): the best policies land 49,
# 44 and 45 % of the card's 100 episodes (seed 7; mean 46 %), the vision baseline 36 %, the
# teacher 91 %; the release shipped the third (its training evaluations were the highest).
# The first two were best before their first DDPG frame; by the end DDPGfD had lowered them to
# 28 % and 35 %: the critic, new at that point, pulls the actor off the teacher's labels. The
# crashes are touchdowns faster than 1 m/s or sliding faster than 0.5 m/s across the deck.
# These runs' DDPG phase started its target actor at the random initial weights; since then it
# starts from DAgger's actor. Seed 1073741825 again with that (54 min here beside two runs):
# evaluations 35 / 35 / 40 / 10 % at 0 / 8k / 16k / 24.6k frames; its best by them (16k frames)
# lands 27 % of the card's episodes: on this seed the target was not what pulled it off.
# Before DAgger: DDPGfD from the vision baseline's own flights landed 0 % at 200k frames with
# one frame, and 0 % at 25k-100k frames with the stack; cloning those flights alone landed 0 of
# 20: a cloned policy drifts into states no flight of the expert labels.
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
  size: 32768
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
  dagger_rounds: 14         # DAgger from the teacher before any collection
  dagger_episodes: 20
  dagger_updates: 2000
optim:
  updates_per_batch: 32
eval:
  interval: 8192
logger:
  checkpoint_interval: 8192
