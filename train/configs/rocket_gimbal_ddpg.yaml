# rocket/gimbal with DDPG: planar landing on the moving pad with [throttle, gimbal] (the
# rocket paper's dynamics, continuous thrust vectoring instead of its 4 discrete actions).
# Trained as DDPGfD: the actor acts every 0.06 s (each action held for three of the task's
# 0.02 s steps, as the shipped policy does), rewards x 0.01, inputs scaled to order one, and
# 100 scripted-pilot episodes seed the buffer with behaviour cloning (weight 10, no Q
# filter: with it the critic rated the actor above every demonstration).
algorithm: ddpg
seed: 1073741824            # >= 2**30: never an evaluation seed

device: auto                # cuda when present

env:
  task: rocket/gimbal
  num_envs: 16              # worlds in one mujoco.batch
  task_kwargs: {reward: shaped}
  environment_kwargs: {control_timestep: 0.06}
  reward_scale: 0.01        # Eq. 4's +500 / -200 and per-step terms to order one

collector:
  backend: local            # local | ray
  num_workers: 1            # ray: actors, each with its own batched env
  ray_address: null         # ray: null starts Ray here; "auto" or HOST:6379 joins a cluster
  frames_per_batch: 1024
  total_frames: 150000
  init_random_frames: 10240
  timeout_s: 300.0

replay_buffer:
  size: 500000
  batch_size: 256
  prioritized: false
  alpha: 0.6
  beta: 0.4
  priority_eps: 1.0e-6
  checkpoint: true

network:
  actor_hidden: [256, 256]
  critic_hidden: [256, 256]
  activation: relu
  # rocket: x, y, vx, vy, theta, omega; pad: x_t, v_t; gimbal angle (rad)
  input_scales: {rocket: [0.2, 0.1, 0.5, 0.5, 5.0, 2.0], pad: [0.2, 1.0], gimbal_angle: 4.0}

exploration:
  noise: gaussian           # ou | gaussian
  sigma: 0.05
  sigma_end: 0.01
  theta: 0.15
  annealing_frames: 100000

loss:
  gamma: 0.995
  tau: 0.005
  loss_function: l2

demonstrations:
  episodes: 100             # baseline episodes kept in the buffer (DDPGfD)
  bc_weight: 10.0           # behaviour cloning on them
  q_filter: false           # only where the critic prefers the demonstration

optim:
  actor_lr: 1.0e-4
  critic_lr: 1.0e-3
  weight_decay: 0.0
  grad_clip: 1.0
  updates_per_batch: 64

logger:
  dir: null                 # default runs/<recipe>-<timestamp>
  tensorboard: true         # when tensorboard is installed
  checkpoint_interval: 50000

eval:
  interval: 25000
  episodes: 20
  seed: 0
  task_kwargs: {}
