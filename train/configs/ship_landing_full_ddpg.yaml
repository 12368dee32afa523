# ship_landing/full with DDPG: 6-DoF landing through the body-rate loop ([collective, roll
# rate, pitch rate, yaw rate]), pitching and rolling deck, wind and gusts.
# Trained as DDPGfD: the actor acts every 0.04 s (each action held for two of the task's
# 0.02 s steps, as its released policy did), scaled rewards, inputs scaled to order one, and
# 50 PID episodes seed the buffer with behaviour cloning (weight 10, no Q filter: with it
# the critic rated the actor above every demonstration). Its last release landed 69 % of the
# card's episodes (3 seeds 67 / 37 / 69 %); ship_landing_full_td3, without demonstrations,
# replaced it.
algorithm: ddpg
env:
  task: ship_landing/full
  num_envs: 32
  task_kwargs: {reward: scaled}
  environment_kwargs: {control_timestep: 0.04}
collector:
  total_frames: 250000
network:
  actor_hidden: [400, 300]
  critic_hidden: [400, 300]
  input_scales:
    relative_position: 0.1
    relative_velocity: 0.2
    relative_height: 0.07
    acceleration: 0.1
    deck_heave: 0.5
demonstrations:
  episodes: 50              # baseline episodes kept in the buffer (DDPGfD)
  bc_weight: 10.0           # behaviour cloning on them
