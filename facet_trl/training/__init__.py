"""Training: recipes, the two FACET stages and the baselines on TorchRL's collector and PPO loss."""

from facet_trl.training.agent import Agent, build_agent, student_agent
from facet_trl.training.checkpoint import CheckpointError, load_checkpoint, rng_state, save_checkpoint, set_rng_state
from facet_trl.training.checkpoint_average import average_checkpoints
from facet_trl.training.config import Recipe
from facet_trl.training.estimator_training import EstimatorTrainer
from facet_trl.training.ppo import PPO, NonFiniteLossError, PPOConfig
from facet_trl.training.recipes import load_recipe
from facet_trl.training.trainer import Trainer, TrainingStopped, load_agent_from

__all__ = [
    "PPO",
    "Agent",
    "CheckpointError",
    "EstimatorTrainer",
    "NonFiniteLossError",
    "PPOConfig",
    "Recipe",
    "Trainer",
    "TrainingStopped",
    "average_checkpoints",
    "build_agent",
    "load_agent_from",
    "load_checkpoint",
    "load_recipe",
    "rng_state",
    "save_checkpoint",
    "set_rng_state",
    "student_agent",
]
