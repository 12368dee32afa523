# rocket/discrete with DQfD (Hester et al. 2018) over Double DQN: 50 demonstrations from the
# scripted pilot (mjland.controllers), kept in the buffer for good with a priority bonus;
# 10000 pre-training updates on them alone; then 1-step + 10-step TD + large-margin loss
# (margin 0.8, demonstrations only) + L2 1e-5, prioritized replay. Network, gamma, lr,
# batch and buffer are the rocket paper's (rocket_discrete_dqn); inputs scaled to order one.
algorithm: dqn
seed: 1073741824            # >= 2**30: never an evaluation seed
device: auto                # cuda when present

env:
  task: rocket/discrete
  num_envs: 16              # worlds in one mujoco.batch
  task_kwargs: {reward: shaped}
  environment_kwargs: {}
  reward_scale: 1.0         # rewards learned from x this (logs keep the task's)

collector:
  backend: local            # local | ray
  num_workers: 1            # ray: actors, each with its own batched env
  ray_address: null         # ray: null starts Ray here; "auto" or HOST:6379 joins a cluster
  frames_per_batch: 320     # 20 steps per world: n-step windows end at batch ends
  total_frames: 150000
  init_random_frames: 5120  # paper: replay start 5000
  timeout_s: 300.0

replay_buffer:
  size: 200000
  batch_size: 128
  prioritized: true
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
  eps_start: 0.05          # the pre-trained policy already lands: explore around it
  eps_end: 0.01
  annealing_frames: 100000

loss:
  gamma: 0.995
  double: true
  n_steps: 10
  loss_function: smooth_l1
  target_update: soft       # soft | hard
  tau: 0.01
  hard_update_interval: 1000

optim:
  lr: 2.5e-4
  weight_decay: 0.0
  grad_clip: 10.0          # the paper's 1.0 starves the margin loss beside TD errors of ~100
  updates_per_batch: 80     # one update per 4 frames

dqfd:
  enabled: true
  demo_episodes: 50
  pretrain_updates: 10000
  margin: 0.8
  lambda_nstep: 1.0
  lambda_margin: 1.0
  lambda_l2: 1.0e-5
  priority_bonus: 1.0

logger:
  dir: null                 # default runs/<recipe>-<timestamp>
  tensorboard: true         # when tensorboard is installed
  checkpoint_interval: 25000

eval:
  interval: 25000
  episodes: 20
  seed: 0
  task_kwargs: {}
