# rocket/discrete with DQfD (Hester et al. 2018) over Double DQN: 50 demonstrations from the
# scripted pilot, kept in the buffer for good with a priority bonus; 10000 pre-training
# updates on them alone; then 1-step + 10-step TD + large-margin loss (margin 0.8,
# demonstrations only) + L2 1e-5, prioritized replay. Network, gamma, lr, batch and buffer
# are the rocket paper's (the DQN defaults); inputs scaled to order one.
algorithm: dqn
env:
  task: rocket/discrete
  task_kwargs: {reward: shaped}
collector:
  frames_per_batch: 320     # 20 steps per world: n-step windows end at batch ends
  total_frames: 150000
replay_buffer:
  prioritized: true
network:
  input_scales: {rocket: [0.2, 0.1, 0.5, 0.5, 5.0, 2.0], pad: [0.2, 1.0]}
exploration:
  eps_start: 0.05           # the pre-trained policy already lands: explore around it
  eps_end: 0.01
  annealing_frames: 100000
loss:
  double: true
  n_steps: 10
optim:
  grad_clip: 10.0           # the paper's 1.0 starves the margin loss beside TD errors of ~100
  updates_per_batch: 80     # one update per 4 frames
dqfd:
  enabled: true
  demo_episodes: 50
  pretrain_updates: 10000
logger:
  checkpoint_interval: 25000
eval:
  interval: 25000
