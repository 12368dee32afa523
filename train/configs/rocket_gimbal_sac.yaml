# rocket/gimbal with SAC, a comparison beside the TD3 recipe (rocket_gimbal_td3): the same
# reward (`potential` with discount 1, the step cost and crash grading), control step (0.1 s),
# gamma, normalised inputs, buffer, batch and updates per frame, so that only the algorithm
# differs. SAC's own defaults (train/sac.py): learning rates 3e-4, alpha tuned towards an
# entropy of -2 (two actions), twin critics.
algorithm: sac
env:
  task: rocket/gimbal
  num_envs: 32
  task_kwargs: {reward: potential, discount: 1.0, step_cost: 0.005, crash_grading: 0.75}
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
