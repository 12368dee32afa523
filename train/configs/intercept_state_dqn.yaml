# intercept/state with Double DQN, 10-step returns and reward=potential: scalars (target
# offset, distance, time fraction) plus 8 range rays and the vertical clearance, 5 discrete
# 1-second actions. The counter-drone paper's hyperparameters where they carry over: epsilon
# 1 -> 0.1 over 15k, warm-up 180, soft target tau 0.001 (keras-rl's meaning), gamma 0.99,
# lr 2.5e-4. reward=potential pays the drop in the saturated distance to the target
# (docs/domains.md) with the terminal +-1, where the paper's step penalty by bracket left plain
# DQN at 0 %. gamma 0.99 over 1 s actions is a horizon of about 100 actions, far beyond an
# episode (about 9 actions to a catch), so every step of a chase sees the catch.
algorithm: dqn
env:
  task: intercept/state
  num_envs: 16
  task_kwargs: {reward: potential, discount: 0.99}
collector:
  frames_per_batch: 320     # 20 steps per world
  total_frames: 40000
  init_random_frames: 180   # paper: warm-up 180
replay_buffer:
  size: 100000
  batch_size: 32
network:
  hidden: [256, 256]
exploration:
  eps_end: 0.1
  annealing_frames: 15000
loss:
  gamma: 0.99
  double: true
  n_steps: 10
  tau: 0.001
optim:
  grad_clip: 10.0
  updates_per_batch: 80     # one update per 4 frames
logger:
  checkpoint_interval: 5000
eval:
  interval: 10000
