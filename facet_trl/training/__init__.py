"""Training: PPO on TorchRL parts."""

from facet_trl.training.ppo import PPO, PPOConfig

__all__ = ["PPO", "PPOConfig"]
