# intercept/depth with Dueling Double DQN, prioritized replay, 10-step returns and
# reward=potential: the counter-drone paper's Model-3 (84x84 depth with the detection box and
# dart-board rings, a CNN torso fused with the scalars; dueling 'avg', PER memory alpha 0.6
# beta 0.4, epsilon 1 -> 0.1 over 15k, warm-up 180, soft tau 0.001, gamma 0.99, lr 2.5e-4),
# without demonstrations. reward=potential pays the drop in the saturated distance to the
# target with the terminal +-1 (docs/domains.md); gamma 0.99 over 1 s actions looks about
# 100 actions ahead, past a whole chase (about 9 actions to a catch). 40k frames where the
# paper ran 75k. The paper's memory is 100k; 50k here, as a depth transition holds two 84x84
# float32 images (56 kB).
algorithm: dqn
env:
  task: intercept/depth
  num_envs: 16
  task_kwargs: {reward: potential, discount: 0.99}
collector:
  frames_per_batch: 320     # 20 steps per world
  total_frames: 40000
  init_random_frames: 200   # paper: warm-up 180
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
  n_steps: 10
  tau: 0.001
optim:
  grad_clip: 10.0
  updates_per_batch: 20     # one update per 16 frames (a CNN update costs ~0.2 s on a CPU core)
logger:
  checkpoint_interval: 5000
eval:
  interval: 10000
