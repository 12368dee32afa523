# rocket/discrete with prioritized replay (alpha 0.6, beta 0.4 annealed to 1 over the run, as
# Schaul et al. 2016 do). Otherwise rocket_discrete_dqn.
algorithm: dqn
env:
  task: rocket/discrete
  task_kwargs: {reward: shaped}
  reward_scale: 0.01
network:
  input_scales: {rocket: [0.2, 0.1, 0.5, 0.5, 5.0, 2.0], pad: [0.2, 1.0]}
replay_buffer:
  prioritized: true
  beta_end: 1.0
