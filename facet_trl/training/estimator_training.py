"""The history estimator's regression, trained with truncated BPTT over rollout sequences.

Each env's ``T`` collected steps form one sequence. TorchRL's ``GRUModule`` in recurrent
mode starts it from the recurrent state stored at its first step (the state the
estimator had during collection, detached: truncated BPTT) and restarts at every
``is_init``. The loss is the mean squared error to the target (the teacher encoder's
latent, computed now and detached, or explicit observation keys), masked where
``is_init`` is set (the authors' mask: the first step of an episode has no history).
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.modules import set_recurrent_mode

from facet_trl.training.config import EstimatorTrainConfig
from facet_trl.training.ppo import NonFiniteLossError

Target = Callable[[TensorDictBase], torch.Tensor]


def masked_mse(pred: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Mean over the valid rows ``valid`` [..., 1] of the squared error averaged over features."""
    weight = valid.to(pred.dtype)
    return ((pred - target).square().mean(-1, keepdim=True) * weight).sum() / weight.sum().clamp_min(1.0)


def latent_target(encoder: nn.Module) -> Target:
    """The teacher encoder's ``priv_latent`` for the batch, without gradients."""

    def target(td: TensorDictBase) -> torch.Tensor:
        with torch.no_grad():
            return encoder(td.select(*encoder.in_keys).clone(False))["priv_latent"]

    return target


def explicit_target(keys: tuple[str, ...]) -> Target:
    """The concatenated observation ``keys`` (the concurrent-estimation baseline)."""

    def target(td: TensorDictBase) -> torch.Tensor:
        return torch.cat([td.get(k) for k in keys], -1)

    return target


class EstimatorTrainer:
    """Regresses ``estimator``'s ``priv_estimate`` on ``target(batch)``.

    Args:
        estimator: the recurrent estimator (:func:`facet_trl.modules.make_estimator`).
        target: maps a ``[n, T]`` batch to the ``[n, T, D]`` regression target.
        cfg: optimiser and epochs.
    """

    def __init__(self, estimator: nn.Module, target: Target, cfg: EstimatorTrainConfig):
        self.estimator, self.target, self.cfg = estimator, target, cfg
        self.optimizer = torch.optim.Adam(estimator.parameters(), lr=cfg.lr)

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """``cfg.epochs`` passes over ``batch`` [N, T] in minibatches of whole env sequences."""
        losses = []
        for _ in range(self.cfg.epochs):
            for envs in torch.randperm(batch.shape[0], device=batch.device).chunk(self.cfg.minibatches):
                loss = self.loss(batch[envs])
                if not torch.isfinite(loss):
                    raise NonFiniteLossError(f"non-finite estimator loss: {float(loss)}")
                self.optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(self.estimator.parameters(), self.cfg.max_grad_norm)
                self.optimizer.step()
                losses.append(float(loss.detach()))
        return {"estimator_loss": sum(losses) / len(losses)}

    def loss(self, seq: TensorDictBase) -> torch.Tensor:
        """The masked regression loss of the ``[n, T]`` sequences ``seq``."""
        inputs = seq.select(*self.estimator.in_keys).clone(False)
        with set_recurrent_mode(True):
            pred = self.estimator(inputs)["priv_estimate"]
        return masked_mse(pred, self.target(seq), ~seq.get("is_init"))

    @torch.no_grad()
    def evaluate(self, batch: TensorDictBase) -> float:
        """The loss on ``batch`` without updating (for monitoring)."""
        return float(self.loss(batch))
