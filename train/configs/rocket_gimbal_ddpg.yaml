# rocket/gimbal with DDPG: planar landing on the moving pad with [throttle, gimbal] (the
# rocket paper's dynamics, continuous thrust vectoring instead of its 4 discrete actions).
# Trained as DDPGfD: the actor acts every 0.06 s (each action held for three of the task's
# 0.02 s steps, as the shipped policy does), rewards x 0.01, inputs scaled to order one, and
# 100 scripted-pilot episodes seed the buffer with behaviour cloning (weight 10, no Q
# filter: with it the critic rated the actor above every demonstration).
algorithm: ddpg
env:
  task: rocket/gimbal
  task_kwargs: {reward: shaped}
  environment_kwargs: {control_timestep: 0.06}
  reward_scale: 0.01        # Eq. 4's +500 / -200 and per-step terms to order one
collector:
  total_frames: 150000
network:
  input_scales: {rocket: [0.2, 0.1, 0.5, 0.5, 5.0, 2.0], pad: [0.2, 1.0], gimbal_angle: 4.0}
exploration:
  sigma: 0.05
  sigma_end: 0.01
  annealing_frames: 100000
loss:
  gamma: 0.995
demonstrations:
  episodes: 100             # baseline episodes kept in the buffer (DDPGfD)
  bc_weight: 10.0           # behaviour cloning on them
eval:
  interval: 25000
