# intercept/state with DQfD (Hester et al. 2018, as the counter-drone paper uses it) over
# Double DQN: 50 demonstrations from the scripted A* pursuit, kept in the buffer for good;
# 1000 pre-training updates on them alone; then 1-step + 10-step TD + large-margin loss
# (margin 0.8, demonstrations only) + L2 1e-5. Otherwise intercept_state_dqn's setup.
algorithm: dqn
env:
  task: intercept/state
collector:
  frames_per_batch: 320     # 20 steps per world: n-step windows end at batch ends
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
dqfd:
  enabled: true
  demo_episodes: 50
logger:
  checkpoint_interval: 5000
eval:
  interval: 10000
