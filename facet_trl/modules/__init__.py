"""Reusable TensorDict modules: normaliser, MLP block, asymmetric actor and critic, encoder and estimator."""

from facet_trl.modules.actor_critic import ActorCriticConfig, gaussian_actor, make_actor, make_critic
from facet_trl.modules.estimator import (
    EstimatorConfig,
    estimator_primer,
    make_estimator,
    make_priv_encoder,
    student_from_teacher,
)
from facet_trl.modules.networks import ConcatMLP, NetworkConfig
from facet_trl.modules.normalizer import EmpiricalNormalizer

__all__ = [
    "ActorCriticConfig",
    "ConcatMLP",
    "EmpiricalNormalizer",
    "EstimatorConfig",
    "NetworkConfig",
    "estimator_primer",
    "gaussian_actor",
    "make_actor",
    "make_critic",
    "make_estimator",
    "make_priv_encoder",
    "student_from_teacher",
]
