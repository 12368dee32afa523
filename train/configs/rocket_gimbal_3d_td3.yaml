# rocket/gimbal_3d with TD3, no demonstrations: the rocket/gimbal TD3 recipe (reward=potential
# at discount 1, a cost of 0.005 per 0.1 s step, graded crashes; actions held 0.1 s, gamma 0.99,
# a horizon of 100 steps, 10 s; Gaussian noise 0.3 annealed to 0.05 over 250k frames; inputs
# normalised from random-action statistics) on the free-flying rocket, whose four actions
# (throttle, two gimbal axes, roll RCS) need about twice the frames: the planar recipe's 1M
# frames left it at 10 %, the first evaluations above 50 % came after 1.2M.
algorithm: ddpg
env:
  task: rocket/gimbal_3d
  num_envs: 32
  task_kwargs: {reward: potential, discount: 1.0, step_cost: 0.005, crash_grading: 0.75}
  environment_kwargs: {control_timestep: 0.1}
collector:
  total_frames: 2000000
loss:
  gamma: 0.99
  td3: true
exploration:
  sigma: 0.3
  sigma_end: 0.05
  annealing_frames: 250000
network:
  input_scales: auto
eval:
  interval: 25000
logger:
  checkpoint_interval: 25000
