# ship_landing/vertical with PPO on 64 batched worlds, a comparison beside the DDPG recipe:
# the same reward (`potential`, discount 0.98), control step (0.1 s) and input scales. Each
# batch is 64 worlds x 64 steps (6.4 s each, about one descent), swept 10 times in
# minibatches of 512 (train/ppo.py); GAE lambda 0.95, clip 0.2. On-policy learning needs
# more frames than the off-policy recipes: 2M here.
algorithm: ppo
env:
  task: ship_landing/vertical
  num_envs: 64
  task_kwargs: {reward: potential, discount: 0.98}
  environment_kwargs: {control_timestep: 0.1}
collector:
  frames_per_batch: 4096
  total_frames: 2000000
replay_buffer:
  size: 4096
loss:
  gamma: 0.98
network:
  input_scales: {relative_height: 0.07, relative_velocity: 0.2, acceleration: 0.1, deck_heave: 0.5}
eval:
  interval: 100000
logger:
  checkpoint_interval: 100000
