"""Reusable TensorDict modules: normaliser, MLP block, asymmetric actor and critic."""

from facet_trl.modules.actor_critic import ActorCriticConfig, make_actor, make_critic
from facet_trl.modules.networks import ConcatMLP, NetworkConfig
from facet_trl.modules.normalizer import EmpiricalNormalizer

__all__ = ["ActorCriticConfig", "ConcatMLP", "EmpiricalNormalizer", "NetworkConfig", "make_actor", "make_critic"]
