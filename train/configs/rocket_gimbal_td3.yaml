# rocket/gimbal with TD3 (DDPG's loss.td3 switch), no demonstrations. The reward is
# `potential` with discount 1: +1 for a landing, -1 for a crash (a touchdown just outside the
# landing limits gives back 0.75 of it, crash_grading), plus the plain difference
# Phi(s') - Phi(s) of the glide-profile potential (docs/domains.md) and a cost of 0.005 per
# 0.1 s step. At the learner's gamma the shaping pays (1 - gamma)|Phi| for hovering where
# Phi < 0 and every run hovered to the time limit; with discount 1 and the step cost, 20 s of
# hovering costs 1, as much as a crash, and a near miss less. The actor acts every 0.1 s
# (each action held for five of the task's 0.02 s steps) with gamma 0.99: a horizon of
# 1 / (1 - gamma) = 100 steps, 10 s, about one descent from 15 m. Exploration noise starts
# wide (sigma 0.3, annealed to 0.05 over 250k frames); inputs are normalised from random-action
# statistics measured once and stored with the policy.
algorithm: ddpg
env:
  task: rocket/gimbal
  num_envs: 32
  task_kwargs: {reward: potential, discount: 1.0, step_cost: 0.005, crash_grading: 0.75}
  environment_kwargs: {control_timestep: 0.1}
collector:
  total_frames: 1000000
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
