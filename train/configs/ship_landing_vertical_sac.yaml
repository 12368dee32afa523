# ship_landing/vertical with SAC, a comparison beside the DDPG recipe: the same reward
# (`potential`, discount 0.98), control step (0.1 s, each action held for five 0.02 s steps),
# gamma, input scales, buffer, batch and updates per frame, so that only the algorithm
# differs. SAC's own defaults (train/sac.py): learning rates 3e-4, alpha tuned towards an
# entropy of -1 (one action), twin critics.
algorithm: sac
env:
  task: ship_landing/vertical
  num_envs: 32
  task_kwargs: {reward: potential, discount: 0.98}
  environment_kwargs: {control_timestep: 0.1}
collector:
  total_frames: 150000
loss:
  gamma: 0.98
network:
  input_scales: {relative_height: 0.07, relative_velocity: 0.2, acceleration: 0.1, deck_heave: 0.5}
eval:
  interval: 25000
logger:
  checkpoint_interval: 25000
