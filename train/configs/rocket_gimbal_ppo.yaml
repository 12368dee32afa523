# rocket/gimbal with PPO on 64 batched worlds, a comparison beside the TD3 recipe
# (rocket_gimbal_td3): the same reward (`potential` with discount 1, the step cost and crash
# grading), control step (0.1 s), gamma and normalised inputs. Each batch is 64 worlds x 64
# steps (6.4 s each, most of a descent), swept 10 times in minibatches of 512 (train/ppo.py);
# GAE lambda 0.95, clip 0.2. On-policy learning needs more frames than the off-policy
# recipes: 2M here.
algorithm: ppo
env:
  task: rocket/gimbal
  num_envs: 64
  task_kwargs: {reward: potential, discount: 1.0, step_cost: 0.005, crash_grading: 0.75}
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
