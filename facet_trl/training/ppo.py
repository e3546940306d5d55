"""One PPO iteration on TorchRL parts: ``Collector`` → GAE → ``ClipPPOLoss`` epochs.

The network normalisers are updated from each collected batch *after* that batch's
epochs, so the log-probabilities recorded at collection and recomputed in the update
come from the same normalisation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector
from torchrl.envs import EnvBase
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from facet_trl.config import ConfigError
from facet_trl.modules.networks import ConcatMLP


@dataclass
class PPOConfig:
    """PPO settings (defaults: the FACET authors' ppo_facet, reference facts §5.4)."""

    steps_per_env: int = 32
    epochs: int = 4
    minibatches: int = 4
    lr: float = 5e-4
    clip: float = 0.2
    entropy_coef: float = 0.004
    critic_coef: float = 1.0
    gamma: float = 0.99
    lmbda: float = 0.95
    max_grad_norm: float = 1.0

    def __post_init__(self) -> None:
        if self.steps_per_env < 1 or self.epochs < 1 or self.minibatches < 1:
            raise ConfigError("ppo.steps_per_env, epochs and minibatches must be >= 1")
        if self.lr <= 0 or not 0 < self.clip < 1:
            raise ConfigError(f"ppo.lr must be > 0 and clip in (0, 1), got lr={self.lr}, clip={self.clip}")


def _normalized_nets(module: torch.nn.Module) -> list[tuple[ConcatMLP, Sequence]]:
    """Every ConcatMLP of ``module`` with the tensordict keys it reads."""
    found = []
    for sub in module.modules():
        inner = getattr(sub, "module", None)
        if isinstance(inner, ConcatMLP) and inner.normalizer is not None:
            found.append((inner, list(sub.in_keys)))
    return found


class PPO:
    """Collects from ``env`` with ``actor`` and updates ``actor`` and ``critic``.

    Args:
        env: a batched TorchRL env (batch size ``[N]``).
        actor: a probabilistic actor writing ``action`` and ``action_log_prob``.
        critic: a value operator writing ``state_value``.
        cfg: PPO settings.
    """

    def __init__(self, env: EnvBase, actor, critic, cfg: PPOConfig | None = None):
        self.cfg = cfg = cfg or PPOConfig()
        self.actor, self.critic = actor, critic
        num_envs = int(env.batch_size[0]) if env.batch_size else 1
        self.frames_per_batch = num_envs * cfg.steps_per_env
        self.collector = Collector(
            env, actor, frames_per_batch=self.frames_per_batch, total_frames=-1, auto_register_policy_transforms=False
        )
        self._batches = iter(self.collector)
        self.advantage = GAE(gamma=cfg.gamma, lmbda=cfg.lmbda, value_network=critic, average_gae=False)
        self.loss = ClipPPOLoss(
            actor, critic, clip_epsilon=cfg.clip, entropy_coeff=cfg.entropy_coef, critic_coeff=cfg.critic_coef,
            loss_critic_type="l2", normalize_advantage=True,
        )
        self.optimizer = torch.optim.Adam(self.loss.parameters(), lr=cfg.lr)
        self.normalized = _normalized_nets(actor) + _normalized_nets(critic)

    def iteration(self) -> dict[str, float]:
        """Collect one batch and run the PPO epochs on it; returns scalar diagnostics."""
        batch = next(self._batches)
        metrics: dict[str, list[float]] = {}
        for _ in range(self.cfg.epochs):
            with torch.no_grad():
                self.advantage(batch)
            flat = batch.reshape(-1)
            for index in torch.randperm(flat.shape[0]).chunk(self.cfg.minibatches):
                losses = self.loss(flat[index])
                total = losses["loss_objective"] + losses["loss_critic"] + losses["loss_entropy"]
                self.optimizer.zero_grad()
                total.backward()
                torch.nn.utils.clip_grad_norm_(self.loss.parameters(), self.cfg.max_grad_norm)
                self.optimizer.step()
                for key in ("loss_objective", "loss_critic", "loss_entropy", "kl_approx", "clip_fraction", "explained_variance"):
                    if key in losses.keys():
                        metrics.setdefault(key, []).append(float(losses[key].detach().mean()))
        self._update_normalizers(batch)
        out = {k: sum(v) / len(v) for k, v in metrics.items()}
        out["reward"] = float(batch["next", "reward"].mean())
        return out

    def _update_normalizers(self, batch: TensorDictBase) -> None:
        for net, keys in self.normalized:
            net.normalizer.update(net.inputs(*[batch.get(k) for k in keys]))

    def close(self) -> None:
        self.collector.shutdown()
