"""Asymmetric actor and critic built from an env's specs.

The actor reads ``actor_keys`` (the teacher: command, proprioceptive history and the
privileged groups; a student swaps the privileged keys for an estimator's output),
the critic always reads ``critic_keys`` (policy + privileged inputs). Both own their
input normaliser (:class:`~facet_trl.modules.normalizer.EmpiricalNormalizer`).

Example:
    >>> env = make_facet_env({"env": {"num_envs": 8}})            # doctest: +SKIP
    >>> actor = make_actor(env.observation_spec, env.action_spec)  # doctest: +SKIP
    >>> env.rollout(10, actor)["action_log_prob"].shape            # doctest: +SKIP
    torch.Size([8, 10])
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from tensordict.nn import AddStateIndependentNormalScale, TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.data import Composite, TensorSpec
from torchrl.modules import IndependentNormal, ProbabilisticActor, ValueOperator

from facet_trl.config import ConfigError
from facet_trl.modules.networks import ConcatMLP, NetworkConfig

TEACHER_KEYS = ("command", "policy", "priv", "ext")


@dataclass
class ActorCriticConfig:
    """Networks of the paper (actor 256³, critic 512-256-256) and their inputs."""

    actor: NetworkConfig = field(default_factory=lambda: NetworkConfig(hidden=(256, 256, 256)))
    critic: NetworkConfig = field(default_factory=lambda: NetworkConfig(hidden=(512, 256, 256)))
    actor_keys: tuple[str, ...] = TEACHER_KEYS
    critic_keys: tuple[str, ...] = TEACHER_KEYS
    init_log_std: float = 0.0
    unnormalized_keys: tuple[str, ...] = ("priv_latent", "priv_estimate")  # produced by other networks


def _input_dims(spec: Composite, keys: Sequence[str], what: str) -> list[int]:
    missing = [k for k in keys if k not in spec.keys(True, True)]
    if missing:
        raise ConfigError(f"{what} inputs {missing} are not in the env's observation spec")
    return [int(spec[k].shape[-1]) for k in keys]


def make_actor(
    observation_spec: Composite, action_spec: TensorSpec, cfg: ActorCriticConfig | None = None,
    pre: Sequence[TensorDictModule] = (),
) -> ProbabilisticActor:
    """A diagonal-Gaussian actor with a state-independent, learned std; writes ``action`` and ``action_log_prob``.

    ``pre`` modules run first inside the actor (FACET's teacher: the privileged encoder, so
    the PPO loss trains it); ``observation_spec`` must then hold their outputs too.
    """
    cfg = cfg or ActorCriticConfig()
    action_dim = int(action_spec.shape[-1])
    normalize = [k not in cfg.unnormalized_keys for k in cfg.actor_keys]
    net = ConcatMLP(_input_dims(observation_spec, cfg.actor_keys, "actor"), action_dim, cfg.actor, normalize)
    scale = AddStateIndependentNormalScale(action_dim, init_value=cfg.init_log_std)
    return gaussian_actor(net, list(cfg.actor_keys), scale, action_spec, pre)


def gaussian_actor(
    net: nn.Module, in_keys: list[str], scale: nn.Module, action_spec: TensorSpec, pre: Sequence[TensorDictModule] = ()
) -> ProbabilisticActor:
    """``net`` (reading ``in_keys``, after the ``pre`` modules) gives the mean, ``scale`` the state-independent std."""
    module = TensorDictSequential(
        *pre,
        TensorDictModule(net, in_keys=in_keys, out_keys=["loc"]),
        TensorDictModule(scale, in_keys=["loc"], out_keys=["loc", "scale"]),
    )
    return ProbabilisticActor(
        module, in_keys=["loc", "scale"], spec=action_spec, distribution_class=IndependentNormal, return_log_prob=True
    )


def actor_mean(actor: ProbabilisticActor) -> TensorDictModule:
    """The module of ``actor`` (made by :func:`gaussian_actor`) that writes the Gaussian's mean ``loc``."""
    return actor.module[0].module[-2]


def mean_action_on(net, in_keys: Sequence, td, key: str, value):
    """``net`` (an actor's mean network, e.g. :func:`actor_mean`'s ``.module``) on ``td``'s ``in_keys`` with
    ``value`` in place of the input ``key``: the action on another latent than the one in ``td``."""
    return net(*[value if k == key else td.get(k) for k in in_keys])


def make_critic(observation_spec: Composite, cfg: ActorCriticConfig | None = None) -> ValueOperator:
    """The asymmetric critic; writes ``state_value``."""
    cfg = cfg or ActorCriticConfig()
    net = ConcatMLP(_input_dims(observation_spec, cfg.critic_keys, "critic"), 1, cfg.critic)
    return ValueOperator(net, in_keys=list(cfg.critic_keys))
