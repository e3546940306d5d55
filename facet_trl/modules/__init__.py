"""Reusable TensorDict modules: normaliser, MLP block, asymmetric actor and critic, encoder, estimator and its GRU, rollout switch."""

from facet_trl.modules.actor_critic import (
    ActorCriticConfig,
    actor_mean,
    gaussian_actor,
    make_actor,
    make_critic,
    mean_action_on,
)
from facet_trl.modules.estimator import (
    EstimatorConfig,
    estimator_primer,
    make_estimator,
    make_priv_encoder,
    student_from_teacher,
)
from facet_trl.modules.gru_sequence import SequenceGRUModule, gru_sequence
from facet_trl.modules.networks import ConcatMLP, NetworkConfig, compile_networks
from facet_trl.modules.normalizer import EmpiricalNormalizer
from facet_trl.modules.policy_switch import PolicySwitch

__all__ = [
    "ActorCriticConfig",
    "ConcatMLP",
    "EmpiricalNormalizer",
    "EstimatorConfig",
    "NetworkConfig",
    "PolicySwitch",
    "SequenceGRUModule",
    "actor_mean",
    "compile_networks",
    "estimator_primer",
    "gaussian_actor",
    "gru_sequence",
    "make_actor",
    "make_critic",
    "make_estimator",
    "make_priv_encoder",
    "mean_action_on",
    "student_from_teacher",
]
