"""Training: PPO on TorchRL parts, atomic checkpoints."""

from facet_trl.training.checkpoint import CheckpointError, load_checkpoint, rng_state, save_checkpoint, set_rng_state
from facet_trl.training.ppo import PPO, PPOConfig

__all__ = ["CheckpointError", "PPO", "PPOConfig", "load_checkpoint", "rng_state", "save_checkpoint", "set_rng_state"]
