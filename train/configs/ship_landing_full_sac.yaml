# ship_landing/full with SAC, a comparison beside the DDPG recipes: the reward of
# ship_landing_full_ppo (`potential` at discount 1, a cost of 0.005 per 0.1 s step), actions
# held 0.1 s, gamma 0.99, normalised inputs, 32 worlds and SAC's own defaults (train/sac.py).
algorithm: sac
env:
  task: ship_landing/full
  num_envs: 32
  task_kwargs: {reward: potential, discount: 1.0, step_cost: 0.005}
  environment_kwargs: {control_timestep: 0.1}
collector:
  total_frames: 500000
loss:
  gamma: 0.99
network:
  input_scales: auto
eval:
  interval: 25000
logger:
  checkpoint_interval: 25000
