# intercept/state with Double DQN: scalars (target offset, distance, time fraction) plus 8
# range rays and the vertical clearance, 5 discrete 1-second actions. The counter-drone
# paper's hyperparameters: 75k steps, epsilon 1 -> 0.1 over 15k, warm-up 180, soft target
# tau 0.001 (keras-rl's meaning), gamma 0.99, lr 2.5e-4.
algorithm: dqn
env:
  task: intercept/state
collector:
  frames_per_batch: 20
  total_frames: 75000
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
  tau: 0.001
optim:
  grad_clip: 10.0
  updates_per_batch: 20     # one update per frame
logger:
  checkpoint_interval: 5000
eval:
  interval: 15000
