"""What runs the tasks for learners: the batched engine and the Gymnasium and TorchRL front-ends."""
