# rocket/discrete with DQN: the rocket paper's setup (reward-shaped Eq. 4, 4 thruster actions,
# pad moving at 0.6 m/s), whose hyperparameters are the DQN defaults (train/dqn.py: gamma
# 0.995, lr 2.5e-4, batch 128, buffer 200k, replay start 5120, soft tau 0.01, an update every
# 4 frames, gradient clip 1.0, epsilon 1.0 -> 0.05, the V4 network). Beyond the paper:
# inputs and rewards scaled to order one.
algorithm: dqn
env:
  task: rocket/discrete
  task_kwargs: {reward: shaped}
  reward_scale: 0.01        # Eq. 4's +500 / -200 and per-step terms to order one
network:
  # rocket: x, y, vx, vy, theta, omega; pad: x_t, v_t (order-one inputs)
  input_scales: {rocket: [0.2, 0.1, 0.5, 0.5, 5.0, 2.0], pad: [0.2, 1.0]}
