# rocket/discrete with DQN.
# The rocket paper's setup: reward-shaped Eq. 4, 4 thruster actions, pad moving at 0.6 m/s.
# Paper: gamma 0.995, lr 1e-4..3e-4, batch 128, buffer 100k-200k, replay start 5000, soft
# tau 0.01, an update every 4 steps, gradient clip 1.0, epsilon 1.0 -> 0.05. network.hidden
# takes the paper's V1 (2x128), V2 (2x256), V3 / V4 (512-256-128); V4 was the most robust
# (78 % over 100 randomized trials). Beyond the paper: inputs and rewards scaled to order one.
algorithm: dqn
seed: 1073741824            # >= 2**30: never an evaluation seed
device: auto                # cuda when present

env:
  task: rocket/discrete
  num_envs: 16              # worlds in one mujoco.batch
  task_kwargs: {reward: shaped}
  environment_kwargs: {}
  reward_scale: 0.01        # Eq. 4's +500 / -200 and per-step terms to order one

collector:
  backend: local            # local | ray
  num_workers: 1            # ray: actors, each with its own batched env
  ray_address: null         # ray: null starts Ray here; "auto" or HOST:6379 joins a cluster
  frames_per_batch: 256
  total_frames: 512000      # paper: 500 episodes of <= 1000 steps
  init_random_frames: 5120  # paper: replay start 5000
  timeout_s: 300.0

replay_buffer:
  size: 200000
  batch_size: 128
  prioritized: false
  alpha: 0.6
  beta: 0.4
  priority_eps: 1.0e-6
  checkpoint: true

network:
  hidden: V4                # V1 | V2 | V3 | V4 | [sizes...]
  activation: relu
  # rocket: x, y, vx, vy, theta, omega; pad: x_t, v_t (order-one inputs)
  input_scales: {rocket: [0.2, 0.1, 0.5, 0.5, 5.0, 2.0], pad: [0.2, 1.0]}
  dueling: false
  cnn_channels: [32, 64, 64]  # only for image observations
  cnn_kernels: [8, 4, 3]
  cnn_strides: [4, 2, 1]

exploration:
  eps_start: 1.0
  eps_end: 0.05
  annealing_frames: 250000

loss:
  gamma: 0.995
  double: false
  n_steps: 1
  loss_function: smooth_l1
  target_update: soft       # soft | hard
  tau: 0.01
  hard_update_interval: 1000

optim:
  lr: 2.5e-4
  weight_decay: 0.0
  grad_clip: 1.0
  updates_per_batch: 64     # one update per 4 frames

dqfd:
  enabled: false
  demo_episodes: 20
  pretrain_updates: 1000
  margin: 0.8
  lambda_nstep: 1.0
  lambda_margin: 1.0
  lambda_l2: 1.0e-5
  priority_bonus: 1.0

logger:
  dir: null                 # default runs/<recipe>-<timestamp>
  tensorboard: true         # when tensorboard is installed
  checkpoint_interval: 50000

eval:
  interval: 50000
  episodes: 20
  seed: 0
  task_kwargs: {}
