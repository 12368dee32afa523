# rocket/gimbal with SAC, a comparison beside the TD3 recipe (rocket_gimbal_td3): the same
# reward (`potential` with discount 1, the step cost and crash grading), control step (0.1 s),
# gamma, normalised inputs, buffer, batch and updates per frame, so that only the algorithm
# differs. SAC's own defaults (train/sac.py): learning rates 3e-4, alpha tuned towards an
# entropy of -2 (two actions), twin critics; but alpha starts at 0.001, not 1: from 1 every
# evaluation to 500k frames was a timeout (hovering), 0 % of the card's episodes. From 0.001
# (alpha about 3e-4 from 400k frames; seed 1073741824, 500k frames in 47 min beside another
# run) the evaluations rose from 250k frames to 25-35 %, and the best policy lands 47 % of the
# card's episodes (TD3 100 %).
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
  alpha_init: 0.001
network:
  input_scales: auto
eval:
  interval: 25000
logger:
  checkpoint_interval: 25000
