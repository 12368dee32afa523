# intercept/state with DQfD (Hester et al. 2018, as the counter-drone paper uses it) over
# Double DQN: 50 demonstrations from the scripted A* pursuit, kept in the buffer for good;
# 1000 pre-training updates on them alone; then 1-step + 10-step TD + large-margin loss
# (margin 0.8, demonstrations only) + L2 1e-5. Otherwise intercept_state_dqn's setup.
algorithm: dqn
seed: 1073741824            # >= 2**30: never an evaluation seed
device: auto                # cuda when present

env:
  task: intercept/state
  num_envs: 16              # worlds in one mujoco.batch
  task_kwargs: {}
  environment_kwargs: {}
  reward_scale: 1.0         # rewards learned from x this (logs keep the task's)

collector:
  backend: local            # local | ray
  num_workers: 1            # ray: actors, each with its own env
  ray_address: null         # ray: null starts Ray here; "auto" or HOST:6379 joins a cluster
  frames_per_batch: 320     # 20 steps per world: n-step windows end at batch ends
  total_frames: 40000
  init_random_frames: 180   # paper: warm-up 180
  timeout_s: 300.0

replay_buffer:
  size: 100000
  batch_size: 32
  prioritized: false
  alpha: 0.6
  beta: 0.4
  priority_eps: 1.0e-6
  checkpoint: true

network:
  hidden: [256, 256]        # or a preset V1-V4
  activation: relu
  input_scales: {}          # factor per observation key (order-one inputs)
  dueling: false
  cnn_channels: [32, 64, 64]  # only for image observations
  cnn_kernels: [8, 4, 3]
  cnn_strides: [4, 2, 1]

exploration:
  eps_start: 1.0
  eps_end: 0.1
  annealing_frames: 15000

loss:
  gamma: 0.99
  double: true
  n_steps: 10
  loss_function: smooth_l1
  target_update: soft       # soft | hard
  tau: 0.001
  hard_update_interval: 1000

optim:
  lr: 2.5e-4
  weight_decay: 0.0
  grad_clip: 10.0
  updates_per_batch: 80     # one update per 4 frames

dqfd:
  enabled: true
  demo_episodes: 50
  pretrain_updates: 1000
  margin: 0.8
  lambda_nstep: 1.0
  lambda_margin: 1.0
  lambda_l2: 1.0e-5
  priority_bonus: 1.0

logger:
  dir: null                 # default runs/<recipe>-<timestamp>
  tensorboard: true         # when tensorboard is installed
  checkpoint_interval: 5000

eval:
  interval: 10000
  episodes: 20
  seed: 0
  task_kwargs: {}
