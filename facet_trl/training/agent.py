"""The networks of each training stage, built from the env's specs and the recipe's model.

An :class:`Agent` holds the modules a stage trains and the three views the trainer needs:
``policy`` (what the collector runs: estimator, then actor), ``actor`` (what the PPO loss
differentiates: for the teacher the encoder and the actor head, so PPO trains both) and
``critic`` (always privileged). A student also keeps its (frozen, untrained) ``teacher``
actor: the policy of its teacher-collected batches and not part of its checkpoints.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import torch
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.data import Composite, TensorSpec, Unbounded

from facet_trl.modules import (
    ActorCriticConfig,
    make_actor,
    make_critic,
    make_estimator,
    make_priv_encoder,
    student_from_teacher,
)
from facet_trl.modules.estimator import estimate_dim
from facet_trl.training.config import ModelConfig


@dataclass
class Agent:
    policy: TensorDictSequential
    actor: nn.Module
    critic: nn.Module
    estimator: TensorDictSequential | None = None
    encoder: TensorDictModule | None = None
    teacher: nn.Module | None = None

    def modules(self) -> dict[str, nn.Module]:
        """The trained modules by name (what a checkpoint stores)."""
        named = {"actor": self.actor, "critic": self.critic, "estimator": self.estimator, "encoder": self.encoder}
        return {k: v for k, v in named.items() if v is not None}

    def to(self, device: torch.device | str) -> Agent:
        for module in [*self.modules().values(), *([self.teacher] if self.teacher is not None else [])]:
            module.to(device)
        return self


def _with(spec: Composite, key: str, dim: int) -> Composite:
    spec = spec.clone()
    spec[key] = Unbounded(shape=(*spec.shape, dim), device=spec.device)
    return spec


def _ac_config(model: ModelConfig, actor_keys: tuple[str, ...]) -> ActorCriticConfig:
    return ActorCriticConfig(actor=model.actor, critic=model.critic, actor_keys=actor_keys,
                             critic_keys=model.critic_keys, init_log_std=model.init_log_std)


def build_agent(stage: str, observation_spec: Composite, action_spec: TensorSpec, model: ModelConfig) -> Agent:
    """The untrained networks of ``stage`` (for ``student`` the teacher's shape; load the teacher into it
    with :func:`teacher_agent` and convert it with :func:`student_agent`)."""
    critic = make_critic(observation_spec, _ac_config(model, model.actor_keys))
    if stage == "ppo":
        actor = make_actor(observation_spec, action_spec, _ac_config(model, model.actor_keys))
        return Agent(policy=TensorDictSequential(actor), actor=actor, critic=critic)
    if stage == "concurrent":
        est_cfg = model.estimator
        estimator = make_estimator(observation_spec, est_cfg)
        spec = _with(observation_spec, "priv_estimate", estimate_dim(observation_spec, est_cfg))
        actor = make_actor(spec, action_spec, _ac_config(model, (*model.actor_keys, "priv_estimate")))
        return Agent(policy=TensorDictSequential(estimator, actor), actor=actor, critic=critic, estimator=estimator)
    if stage in ("teacher", "student"):
        est_cfg = dataclasses.replace(model.estimator, targets=None)
        encoder = make_priv_encoder(observation_spec, est_cfg)
        estimator = make_estimator(observation_spec, est_cfg)
        spec = _with(observation_spec, "priv_latent", est_cfg.latent_dim)
        actor = make_actor(spec, action_spec, _ac_config(model, (*model.actor_keys, "priv_latent")), pre=[encoder])
        return Agent(policy=TensorDictSequential(estimator, actor), actor=actor, critic=critic, estimator=estimator,
                     encoder=encoder)
    raise ValueError(f"unknown stage {stage!r}")


def student_agent(teacher: Agent, action_spec: TensorSpec, estimator: TensorDictSequential | None = None) -> Agent:
    """Stage 2 from a trained teacher: the actor copied from the teacher's, reading the estimate;
    critic and (frozen, for the estimator's targets) encoder carried over, and the teacher's
    estimator unless a new ``estimator`` is given (one that reads other inputs)."""
    if teacher.encoder is None or teacher.estimator is None:
        raise ValueError("a student needs a teacher agent (with encoder and estimator)")
    actor = student_from_teacher(teacher.actor, action_spec)
    teacher.encoder.requires_grad_(False)
    teacher.actor.requires_grad_(False)
    estimator = teacher.estimator if estimator is None else estimator
    return Agent(policy=TensorDictSequential(estimator, actor), actor=actor, critic=teacher.critic,
                 estimator=estimator, encoder=teacher.encoder, teacher=teacher.actor)
