# ship_landing/full with PPO on 64 batched worlds, a comparison beside the DDPG recipes: the
# reward the rocket_gimbal_* recipes learn from, in this domain's form (`potential` at
# discount 1 and a cost of 0.005 per 0.1 s step; docs/domains.md), actions held 0.1 s, gamma
# 0.99 and normalised inputs. Each batch is 64 worlds x 64 steps (6.4 s each), swept 10
# times in minibatches of 512 (train/ppo.py); GAE lambda 0.95, clip 0.2; 2M frames.
algorithm: ppo
env:
  task: ship_landing/full
  num_envs: 64
  task_kwargs: {reward: potential, discount: 1.0, step_cost: 0.005}
  environment_kwargs: {control_timestep: 0.1}
collector:
  frames_per_batch: 4096
  total_frames: 2000000
replay_buffer:
  size: 4096
loss:
  gamma: 0.99
network:
  input_scales: auto
eval:
  interval: 100000
logger:
  checkpoint_interval: 100000
