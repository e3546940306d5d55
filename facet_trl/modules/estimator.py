"""The privileged encoder and the recurrent history estimator of FACET's two stages.

* :func:`make_priv_encoder`: privileged groups (``priv``, ``ext``) -> ``priv_latent`` (an
  MLP, 256 hidden units as the paper); the teacher actor reads the latent.
* :func:`make_estimator`: proprioceptive history -> MLP -> GRU (hidden 256, TorchRL's
  ``GRUModule``; its recurrent mode :mod:`facet_trl.modules.gru_sequence`'s) -> ``priv_estimate``,
  trained to predict ``priv_latent`` (FACET) or,
  with ``targets`` set, explicit observation groups (the concurrent-estimation baseline). Its recurrent
  state ``estimator_hx`` travels in the tensordict and is reset where ``is_init`` is set
  (append ``InitTracker`` and :func:`estimator_primer` to the env).
* :func:`student_from_teacher`: stage 2's actor, a copy of the teacher's weights that
  reads the estimate in place of the privileged latent.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.data import Composite, TensorSpec, Unbounded
from torchrl.envs import TensorDictPrimer
from torchrl.modules import ProbabilisticActor

from facet_trl.modules.actor_critic import _input_dims, actor_mean, gaussian_actor
from facet_trl.modules.gru_sequence import SequenceGRUModule
from facet_trl.modules.networks import ConcatMLP, NetworkConfig


@dataclass
class EstimatorConfig:
    """Privileged encoder and history estimator sizes."""

    priv_keys: tuple[str, ...] = ("priv", "ext")
    history_keys: tuple[str, ...] = ("policy",)
    latent_dim: int = 128
    targets: tuple[str, ...] | None = None  # explicit regression targets (observation keys) instead of the latent
    encoder: NetworkConfig = field(default_factory=lambda: NetworkConfig(hidden=(256,)))
    features: NetworkConfig = field(default_factory=lambda: NetworkConfig(hidden=(128,)))
    feature_dim: int = 128
    hidden: int = 256


def make_priv_encoder(observation_spec: Composite, cfg: EstimatorConfig | None = None) -> TensorDictModule:
    cfg = cfg or EstimatorConfig()
    net = ConcatMLP(_input_dims(observation_spec, cfg.priv_keys, "privileged encoder"), cfg.latent_dim, cfg.encoder)
    return TensorDictModule(net, in_keys=list(cfg.priv_keys), out_keys=["priv_latent"])


def _gru(cfg: EstimatorConfig) -> SequenceGRUModule:
    return SequenceGRUModule(
        input_size=cfg.feature_dim, hidden_size=cfg.hidden,
        in_keys=["estimator_features", "estimator_hx", "is_init"], out_keys=["estimator_out", ("next", "estimator_hx")],
    )


def estimate_dim(observation_spec: Composite, cfg: EstimatorConfig) -> int:
    """Size of ``priv_estimate``: the latent's, or the explicit targets' together."""
    if cfg.targets is None:
        return cfg.latent_dim
    return sum(_input_dims(observation_spec, cfg.targets, "estimator target"))


def make_estimator(observation_spec: Composite, cfg: EstimatorConfig | None = None) -> TensorDictSequential:
    cfg = cfg or EstimatorConfig()
    features = ConcatMLP(_input_dims(observation_spec, cfg.history_keys, "estimator"), cfg.feature_dim, cfg.features)
    head = nn.Linear(cfg.hidden, estimate_dim(observation_spec, cfg))
    return TensorDictSequential(
        TensorDictModule(features, in_keys=list(cfg.history_keys), out_keys=["estimator_features"]),
        _gru(cfg),
        TensorDictModule(head, in_keys=["estimator_out"], out_keys=["priv_estimate"]),
    )


def estimator_primer(hidden: int = 256) -> TensorDictPrimer:
    """The env transform that declares (and zero-initialises) the estimator's recurrent state
    ``estimator_hx`` [1, hidden] (what ``GRUModule.make_tensordict_primer`` makes, from the size alone
    so that env factories in other processes can build it)."""
    return TensorDictPrimer({"estimator_hx": Unbounded(shape=(1, hidden))}, expand_specs=True)


def student_from_teacher(
    teacher: ProbabilisticActor, action_spec: TensorSpec, replace: dict[str, str] | None = None
) -> ProbabilisticActor:
    """An actor with a copy of ``teacher``'s weights that reads other keys (default: ``priv_latent`` -> ``priv_estimate``)."""
    replace = {"priv_latent": "priv_estimate"} if replace is None else replace
    # ProbabilisticActor -> (pre modules..., mean, scale); the student drops the pre modules (the encoder)
    loc, scale = copy.deepcopy(actor_mean(teacher)), copy.deepcopy(teacher.module[0].module[-1])
    return gaussian_actor(loc.module, [replace.get(k, k) for k in loc.in_keys], scale.module, action_spec)
