# intercept/depth with Dueling Double DQN and prioritized replay: the counter-drone paper's
# Model-3 (84x84 depth with the detection box and dart-board rings, a CNN torso fused with
# the scalars; dueling 'avg', PER memory alpha 0.6 beta 0.4, 75k steps, epsilon 1 -> 0.1
# over 15k, warm-up 180, soft tau 0.001, gamma 0.99, lr 2.5e-4). The paper's memory is
# 100k; 50k here, as a depth transition holds two 84x84 float32 images (56 kB).
algorithm: dqn
env:
  task: intercept/depth
collector:
  frames_per_batch: 20
  total_frames: 75000
  init_random_frames: 180   # paper: warm-up 180
replay_buffer:
  size: 50000
  batch_size: 32
  prioritized: true
  checkpoint: false         # gigabytes: resume refills it instead
network:
  hidden: [512]             # after the CNN, fused with the scalars
  dueling: true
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
