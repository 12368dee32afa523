# intercept/depth with DQfD (Hester et al. 2018, as the counter-drone paper uses it):
# demonstrations from the scripted pursuit baseline, kept in the buffer for good with a
# priority bonus; 1000 pre-training updates on them alone; then 1-step + 10-step TD +
# large-margin loss (margin 0.8, on demonstrations only) + L2 1e-5. Dueling, PER, CNN
# torso as in intercept_depth_dqn. Paper: DQfD train 55 %, test 81 %.
algorithm: dqn
env:
  task: intercept/depth
collector:
  frames_per_batch: 320     # 20 steps per world: n-step windows end at batch ends
  total_frames: 40000
  init_random_frames: 200   # paper: warm-up 180
replay_buffer:
  size: 50000
  batch_size: 32
  prioritized: true
  checkpoint: false         # gigabytes: resume refills it (demonstrations re-recorded)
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
dqfd:
  enabled: true
  demo_episodes: 50
logger:
  checkpoint_interval: 5000
eval:
  interval: 10000
