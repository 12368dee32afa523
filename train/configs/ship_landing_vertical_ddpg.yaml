# ship_landing/vertical with TD3 (DDPG's loss.td3 switch), no demonstrations. The reward is
# `potential`: +1 for a landing, -1 for a crash, plus potential-based shaping (gamma Phi(s')
# - Phi(s), with Phi from the clearance and the approach speed's error from a glide profile;
# docs/domains.md), which leaves the best policy what it was while paying progress at every
# step. The actor acts every 0.1 s (each action held for five of the task's 0.02 s steps)
# with gamma 0.98: a horizon of 1 / (1 - gamma) = 50 steps, 5 s, about one descent. The
# shaping's discount is the learner's (the recipe check refuses a mismatch). Exploration
# noise starts wide (sigma 0.3, annealed to 0.05 over 100k frames): at 0.1 some seeds settled
# on diving into the deck before they had landed once. Inputs are scaled to order one.
algorithm: ddpg
env:
  task: ship_landing/vertical
  num_envs: 32
  task_kwargs: {reward: potential, discount: 0.98}
  environment_kwargs: {control_timestep: 0.1}
collector:
  total_frames: 150000
loss:
  gamma: 0.98
  td3: true
exploration:
  sigma: 0.3
  sigma_end: 0.05
  annealing_frames: 100000
network:
  input_scales: {relative_height: 0.07, relative_velocity: 0.2, acceleration: 0.1, deck_heave: 0.5}
eval:
  interval: 25000
logger:
  checkpoint_interval: 25000
