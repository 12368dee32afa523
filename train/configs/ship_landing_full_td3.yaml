# ship_landing/full with TD3, no demonstrations: rocket/gimbal_3d's TD3 recipe on the 6-DoF
# landing through the body-rate loop, airwake and gusts on. reward=potential at discount 1 with
# a cost of 0.005 per 0.1 s step and graded crashes (a touchdown just outside the landing limits
# gives back 0.75 of the crash's -1, so a landing a little too fast or sideways is worth more
# than one far outside them); actions held 0.1 s, gamma 0.99 (a horizon of 100 steps, 10 s);
# Gaussian noise 0.3 annealed to 0.05 over 250k frames; inputs normalised from random-action
# statistics. An earlier TD3 run on reward=potential without graded crashes landed none in
# 425k frames (it reached the deck too fast sideways); the free rocket needed 2M frames.
# One seed (1073741824) so far, 2M frames in 51 min here: its evaluations rose to 40-55 % by
# 1.2M frames and stayed there; its best policy lands 65 % (55-74 %) of the card's 100 episodes
# (seed 7; PID 98 %, the DDPGfD card 69 %), crashing the rest. Not shipped: 90 % not reached.
algorithm: ddpg
env:
  task: ship_landing/full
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
