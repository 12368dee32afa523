# rocket/gimbal with DDPG: planar landing on the moving pad with [throttle, gimbal] (the
# rocket paper's dynamics, continuous thrust vectoring instead of its 4 discrete actions).
algorithm: ddpg
seed: 1073741824            # >= 2**30: never an evaluation seed

device: auto                # cuda when present

env:
  task: rocket/gimbal
  num_envs: 16              # worlds in one mujoco.batch
  task_kwargs: {reward: shaped}
  environment_kwargs: {}

collector:
  backend: local            # local | ray
  num_workers: 1            # ray: actors, each with its own batched env
  ray_address: null         # ray: null starts Ray here; "auto" or HOST:6379 joins a cluster
  frames_per_batch: 1024
  total_frames: 1024000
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

exploration:
  noise: ou                 # ou | gaussian
  sigma: 0.3
  sigma_end: 0.05
  theta: 0.15
  annealing_frames: 500000

loss:
  gamma: 0.995
  tau: 0.005
  loss_function: l2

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
  interval: 100000
  episodes: 20
  seed: 0
  task_kwargs: {}
