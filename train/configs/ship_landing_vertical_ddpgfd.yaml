# ship_landing/vertical with DDPGfD: the shipboard landing paper's setup (collective thrust
# only, distance-based shaping with a strict terminal penalty, JONSWAP heave), scaled to
# order-one returns. The actor acts every 0.04 s (each action held for two of the task's
# 0.02 s steps), inputs are scaled to order one, and 20 PID
# episodes seed the buffer with Q-filtered behaviour cloning (DDPGfD): with this reward and
# without them DDPG settled on hovering (300k frames, 0 % landings) or diving.
algorithm: ddpg
env:
  task: ship_landing/vertical
  num_envs: 32
  task_kwargs: {reward: scaled}
  environment_kwargs: {control_timestep: 0.04}
network:
  input_scales: {relative_height: 0.07, relative_velocity: 0.2, acceleration: 0.1, deck_heave: 0.5}
demonstrations:
  episodes: 20              # baseline episodes kept in the buffer (DDPGfD)
  bc_weight: 1.0            # behaviour cloning on them
  q_filter: true            # only where the critic prefers the demonstration
