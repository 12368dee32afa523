"""TorchRL training for mjland tasks (DDPG and the DQN family); recipes in configs/."""
