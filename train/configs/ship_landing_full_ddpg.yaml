# ship_landing/full with DDPG: 6-DoF landing through the body-rate loop ([collective, roll
# rate, pitch rate, yaw rate]), pitching and rolling deck, wind and gusts.
# Trained as DDPGfD: the actor acts every 0.04 s (each action held for two of the task's
# 0.02 s steps, as the shipped policy does), scaled rewards, inputs scaled to order one, and
# 50 PID episodes seed the buffer with behaviour cloning (weight 10, no Q filter: with it
# the critic rated the actor above every demonstration).
algorithm: ddpg
seed: 1073741824            # >= 2**30: never an evaluation seed

device: auto                # cuda when present

env:
  task: ship_landing/full
  num_envs: 32              # worlds in one mujoco.batch
  task_kwargs: {reward: scaled}
  environment_kwargs: {control_timestep: 0.04}
  reward_scale: 1.0         # rewards learned from x this (logs keep the task's)

collector:
  backend: local            # local | ray
  num_workers: 1            # ray: actors, each with its own batched env
  ray_address: null         # ray: null starts Ray here; "auto" or HOST:6379 joins a cluster
  frames_per_batch: 1024
  total_frames: 250000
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
  actor_hidden: [400, 300]
  critic_hidden: [400, 300]
  activation: relu
  input_scales: {relative_position: 0.1, relative_velocity: 0.2, relative_height: 0.07, acceleration: 0.1, deck_heave: 0.5}

exploration:
  noise: gaussian           # ou | gaussian
  sigma: 0.1
  sigma_end: 0.02
  theta: 0.15
  annealing_frames: 200000

loss:
  gamma: 0.99
  tau: 0.005
  loss_function: l2

demonstrations:
  episodes: 50              # baseline episodes kept in the buffer (DDPGfD)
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
  interval: 50000
  episodes: 20
  seed: 0
  task_kwargs: {}
