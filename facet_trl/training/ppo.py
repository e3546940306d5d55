"""The PPO update on TorchRL parts: GAE (once per batch) → ``ClipPPOLoss`` epochs over one collected batch.

Collection is the caller's (a TorchRL ``Collector``, see :mod:`facet_trl.training.collection`):
``PPO.update(batch)`` takes the ``[N, T]`` batch it yields. GAE bootstraps through
truncations and not through terminations (TorchRL's ``terminated`` vs ``done`` keys).
With ``contact_discount`` each step's γ is multiplied by exp(−n / B) for n of the B watched
bodies touching the ground (the authors' soft termination, reference facts §3.1), passed to
TorchRL's GAE as its per-step ``steps_to_next_obs`` exponent (:func:`contact_discount_steps`).
With ``latent_reg`` > 0 (a teacher only) the loss also pulls the privileged encoder's latent toward
the estimator's estimate recorded at collection (detached): Fu et al.'s regularised online
adaptation (ROA, 2022), so the teacher learns to act on what its estimator can tell from the
history. With ``action_reg`` > 0 (a teacher only) it also holds the actor's mean action on the latent
and on that estimate together (the squared difference, both differentiated): ROA in action space, so
the teacher's actor acts on the estimate as it does on the latent. Both weights ramp up linearly over
the first ``latent_reg_ramp`` of the run.
With ``teacher_action_weight`` > 0 (a student only) the loss also pulls the student's mean action
toward its frozen teacher's on the privileged latent (:mod:`facet_trl.training.teacher_anchor`).
Network normalisers are updated by the caller after the update
(:func:`update_normalizers`), so the log-probabilities recorded at collection and
recomputed here come from the same normalisation.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass
from typing import Literal

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from facet_trl.config import ConfigError
from facet_trl.modules.actor_critic import mean_action_on
from facet_trl.modules.networks import ConcatMLP
from facet_trl.training.losses import masked_mse

LOSS_METRICS = ("loss_objective", "loss_critic", "loss_entropy", "entropy", "kl_approx", "clip_fraction",
                "explained_variance", "latent_reg_loss", "action_reg_loss", "teacher_action_loss")


def adaptive_kl_lr(lr: float, kl: float, desired_kl: float, lr_min: float = 1e-5, lr_max: float = 1e-2) -> float:
    """The next learning rate of the adaptive-KL schedule (rsl_rl's): divided by 1.5 when the minibatch's KL is
    above twice ``desired_kl``, multiplied by 1.5 when below half of it, kept within ``[lr_min, lr_max]``."""
    if kl > 2.0 * desired_kl:
        return max(lr_min, lr / 1.5)
    if kl < 0.5 * desired_kl:
        return min(lr_max, lr * 1.5)
    return lr


class NonFiniteLossError(RuntimeError):
    """A loss or gradient became NaN/inf; the parameters are left as they were before that step."""


@dataclass
class PPOConfig:
    """PPO settings (defaults: the FACET authors' ``ppo_facet``, reference facts §5.4)."""

    steps_per_env: int = 32
    epochs: int = 4
    minibatches: int = 4
    lr: float = 5e-4
    lr_schedule: Literal["fixed", "adaptive_kl"] = "fixed"
    desired_kl: float = 0.01  # adaptive_kl: the rate is divided/multiplied by 1.5 outside [kl/2, 2 kl]
    lr_min: float = 1e-5  # adaptive_kl's floor (rsl_rl's); its ceiling is 1e-2
    clip: float = 0.2
    entropy_coef: float = 0.004
    entropy_coef_final: float | None = 0.0  # linear decay to this over the run (None: constant)
    critic_coef: float = 1.0
    gamma: float = 0.99
    lmbda: float = 0.95
    max_grad_norm: float = 1.0
    bf16: bool = False  # bf16 autocast of the loss forward passes
    # the authors' soft termination: gamma * exp(-n / B) at a step where n of the B watched bodies touch the ground
    contact_discount: bool = False
    # ROA (Fu et al. 2022), teacher only: + latent_reg * MSE(encoder latent, detached estimate), ramped up over the
    # first latent_reg_ramp of the run (0: the full weight from the start)
    latent_reg: float = 0.0
    latent_reg_ramp: float = 0.0
    # teacher only: + action_reg * MSE(actor's mean action on the latent, on the detached estimate), ramped alike
    action_reg: float = 0.0
    # student only: + teacher_action_weight * MSE(student's mean action, the frozen teacher's on the privileged latent)
    teacher_action_weight: float = 0.0

    def __post_init__(self) -> None:
        if self.steps_per_env < 1 or self.epochs < 1 or self.minibatches < 1:
            raise ConfigError("ppo.steps_per_env, epochs and minibatches must be >= 1")
        if self.lr <= 0 or not 0 < self.clip < 1:
            raise ConfigError(f"ppo.lr must be > 0 and clip in (0, 1), got lr={self.lr}, clip={self.clip}")
        if not 0 < self.lr_min <= self.lr:
            raise ConfigError(f"ppo.lr_min must be in (0, ppo.lr], got lr_min={self.lr_min}, lr={self.lr}")
        if not 0 < self.gamma <= 1 or not 0 <= self.lmbda <= 1:
            raise ConfigError(f"ppo.gamma must be in (0, 1] and lmbda in [0, 1], got {self.gamma}, {self.lmbda}")
        if self.contact_discount and self.gamma >= 1:
            raise ConfigError("ppo.contact_discount multiplies gamma by exp(-n / B), which needs gamma < 1")
        if self.latent_reg < 0 or self.action_reg < 0 or not 0 <= self.latent_reg_ramp <= 1:
            raise ConfigError(f"ppo.latent_reg and action_reg must be >= 0 and latent_reg_ramp in [0, 1], got "
                              f"{self.latent_reg}, {self.action_reg}, {self.latent_reg_ramp}")
        if not self.teacher_action_weight >= 0:
            raise ConfigError(f"ppo.teacher_action_weight must be >= 0, got {self.teacher_action_weight}")

    def entropy_at(self, progress: float) -> float:
        """The entropy coefficient at ``progress`` in [0, 1] of the run."""
        if self.entropy_coef_final is None:
            return self.entropy_coef
        return self.entropy_coef + (self.entropy_coef_final - self.entropy_coef) * min(max(progress, 0.0), 1.0)

    def ramp_at(self, progress: float) -> float:
        """The share in [0, 1] of the ROA weights (latent_reg, action_reg) at ``progress`` in [0, 1] of the run."""
        if self.latent_reg_ramp == 0:
            return 1.0
        return min(max(progress, 0.0) / self.latent_reg_ramp, 1.0)

    def latent_reg_at(self, progress: float) -> float:
        """The latent regulariser's weight at ``progress`` in [0, 1] of the run."""
        return self.latent_reg * self.ramp_at(progress)


def contact_discount_steps(contact: torch.Tensor, gamma: float) -> torch.Tensor:
    """``s`` [..., 1] with ``gamma ** s == gamma * exp(-n / B)``, ``n`` the bodies in ``contact`` [..., B] (bool).

    TorchRL's GAE raises its gamma to a per-step ``steps_to_next_obs``; this exponent makes that
    the authors' per-step discount (1 where nothing touches)."""
    touching = contact.to(torch.float32).mean(-1, keepdim=True)  # n / B
    return 1.0 + touching / -math.log(gamma)


def normalized_nets(*modules: nn.Module) -> list[tuple[ConcatMLP, list]]:
    """Every normalising ConcatMLP inside ``modules`` with the tensordict keys it reads."""
    found, seen = [], set()
    for module in modules:
        for sub in module.modules():
            inner = getattr(sub, "module", None)
            if isinstance(inner, ConcatMLP) and inner.normalizer is not None and id(inner) not in seen:
                seen.add(id(inner))
                found.append((inner, list(sub.in_keys)))
    return found


def update_normalizers(nets: list[tuple[ConcatMLP, list]], batch: TensorDictBase) -> None:
    for net, keys in nets:
        net.normalizer.update(net.inputs(*[batch.get(k) for k in keys]))


class PPO:
    """Clipped PPO on ``actor`` (a probabilistic actor writing ``action_log_prob``) and ``critic``.

    Args:
        actor: the actor the loss differentiates (it may contain modules before the
            Gaussian head, e.g. FACET's privileged encoder).
        critic: a value operator writing ``state_value``.
        cfg: PPO settings.
        device: where the update runs.
        encoder: the teacher's privileged encoder inside ``actor`` (writing ``priv_latent``), for
            ``cfg.latent_reg`` and ``cfg.action_reg``; the batch then needs the estimator's ``priv_estimate``
            and ``is_init``.
        mean: the teacher actor's mean module (:func:`facet_trl.modules.actor_mean`, reading ``priv_latent``),
            for ``cfg.action_reg``.
        anchor: a student's :class:`~facet_trl.training.teacher_anchor.TeacherAnchor`, for
            ``cfg.teacher_action_weight``.
    """

    def __init__(self, actor, critic, cfg: PPOConfig | None = None, device: str | torch.device = "cpu",
                 encoder: nn.Module | None = None, anchor=None, mean: TensorDictModule | None = None):
        self.cfg = cfg = cfg or PPOConfig()
        if (cfg.latent_reg > 0 or cfg.action_reg > 0) and encoder is None:
            raise ConfigError("ppo.latent_reg and action_reg need a teacher: a privileged encoder whose latent an "
                              "estimator estimates")
        if cfg.action_reg > 0 and (mean is None or "priv_latent" not in mean.in_keys):
            raise ConfigError("ppo.action_reg needs the teacher actor's mean module, reading 'priv_latent'")
        if cfg.teacher_action_weight > 0 and anchor is None:
            raise ConfigError("ppo.teacher_action_weight needs a student: a frozen teacher actor to compare actions with")
        self.encoder = encoder if cfg.latent_reg > 0 or cfg.action_reg > 0 else None
        self.mean = mean if cfg.action_reg > 0 else None
        self.anchor = anchor if cfg.teacher_action_weight > 0 else None
        self.latent_weight, self.action_weight = cfg.latent_reg_at(0.0), cfg.action_reg * cfg.ramp_at(0.0)
        self.device = torch.device(device)
        # shifted: one critic pass over the observations and the last next-observation (same values, a third of the time)
        self.advantage = GAE(gamma=cfg.gamma, lmbda=cfg.lmbda, value_network=critic, average_gae=False, shifted=True)
        self.loss = ClipPPOLoss(
            actor, critic, clip_epsilon=cfg.clip, entropy_coeff=cfg.entropy_coef, critic_coeff=cfg.critic_coef,
            loss_critic_type="l2", normalize_advantage=True,
        )
        self.optimizer = torch.optim.Adam(self.loss.parameters(), lr=cfg.lr)
        # gradient norms are clipped for the actor and the critic separately (as the authors): the critic's
        # gradients on raw returns are orders of magnitude larger and would otherwise scale the actor's to nothing
        self.param_groups = [[p for p in params.values(True, True) if p.requires_grad]
                             for params in (self.loss.actor_network_params, self.loss.critic_network_params)]

    @property
    def lr(self) -> float:
        return float(self.optimizer.param_groups[0]["lr"])

    def set_progress(self, progress: float) -> None:
        """Schedules that follow the run's progress (entropy coefficient, the ROA weights)."""
        self.loss.entropy_coeff.fill_(self.cfg.entropy_at(progress))
        self.latent_weight = self.cfg.latent_reg_at(progress)
        self.action_weight = self.cfg.action_reg * self.cfg.ramp_at(progress)

    def roa_losses(self, td: TensorDictBase) -> dict[str, torch.Tensor]:
        """ROA's terms on steps with a history: ``latent_reg_loss``, the MSE of the encoder's latent
        (differentiated) to the recorded estimate, and with ``action_reg`` ``action_reg_loss``, the MSE of the
        actor's mean action on the latent to its mean action on the estimate (both differentiated)."""
        latent = self.encoder(td.select(*self.encoder.in_keys).clone(False))["priv_latent"]
        estimate, valid = td.get("priv_estimate").detach(), ~td.get("is_init")
        out = {"latent_reg_loss": masked_mse(latent.float(), estimate, valid)}
        if self.mean is not None:
            net, keys = self.mean.module, self.mean.in_keys
            on_latent, on_estimate = (mean_action_on(net, keys, td, "priv_latent", z) for z in (latent, estimate))
            out["action_reg_loss"] = masked_mse(on_latent.float(), on_estimate.float(), valid)
        return out

    def _autocast(self):
        if not self.cfg.bf16:
            return contextlib.nullcontext()
        return torch.autocast(self.device.type, dtype=torch.bfloat16)

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """The PPO epochs on ``batch`` [N, T]; returns the mean of each loss diagnostic."""
        metrics: dict[str, list[float]] = {}
        rates: list[float] = []  # the rate of each optimiser step (adaptive_kl changes it between minibatches)
        if self.cfg.contact_discount:
            if ("next", "undesired_contact") not in batch.keys(True):
                raise ConfigError("ppo.contact_discount needs the env's ('next', 'undesired_contact') in the batch")
            steps = contact_discount_steps(batch["next", "undesired_contact"], self.cfg.gamma)
            batch.set(self.advantage.tensor_keys.steps_to_next_obs, steps)
        if self.encoder is not None and "priv_estimate" not in batch.keys():
            raise ConfigError("ppo.latent_reg and action_reg need the estimator's 'priv_estimate' in the batch (the "
                              "policy runs it)")
        with torch.no_grad():
            self.advantage(batch)  # once per batch, as rsl_rl and Isaac Lab
        if self.anchor is not None:
            batch.set(self.anchor.target_key, self.anchor.targets(batch))
        flat = batch.select(*self._update_keys(batch)).reshape(-1)  # minibatch indexing copies only what the loss reads
        for epoch in range(self.cfg.epochs):
            for index in torch.randperm(flat.shape[0], device=flat.device).chunk(self.cfg.minibatches):
                minibatch = flat[index]
                with self._autocast():
                    losses = self.loss(minibatch)
                    if self.encoder is not None:
                        losses.update(self.roa_losses(minibatch))
                    if self.anchor is not None:
                        losses["teacher_action_loss"] = self.anchor.loss(minibatch)
                total = losses["loss_objective"] + losses["loss_critic"] + losses["loss_entropy"]
                if self.encoder is not None:
                    total = total + self.latent_weight * losses["latent_reg_loss"]
                if self.mean is not None:
                    total = total + self.action_weight * losses["action_reg_loss"]
                if self.anchor is not None:
                    total = total + self.cfg.teacher_action_weight * losses["teacher_action_loss"]
                if not torch.isfinite(total):
                    parts = {k: float(losses[k]) for k in ("loss_objective", "loss_critic", "loss_entropy",
                                                            "latent_reg_loss", "action_reg_loss",
                                                            "teacher_action_loss")
                             if k in losses.keys()}
                    raise NonFiniteLossError(f"non-finite PPO loss in epoch {epoch}: {parts}")
                self.optimizer.zero_grad()
                total.backward()
                grad_norm = sum(torch.nn.utils.clip_grad_norm_(p, self.cfg.max_grad_norm) for p in self.param_groups)
                if not torch.isfinite(grad_norm):
                    raise NonFiniteLossError(f"non-finite PPO gradient norm in epoch {epoch}")
                rates.append(self.lr)
                self.optimizer.step()
                for key in LOSS_METRICS:
                    if key in losses.keys():
                        metrics.setdefault(key, []).append(float(losses[key].detach().float().mean()))
                if self.cfg.lr_schedule == "adaptive_kl" and "kl_approx" in losses.keys():
                    self._adapt_lr(float(losses["kl_approx"].detach().mean()))
        out = {k: sum(v) / len(v) for k, v in metrics.items()}
        out["lr"] = self.lr  # the rate the next update starts with
        out["lr_mean"] = sum(rates) / len(rates)
        out["entropy_coef"] = float(self.loss.entropy_coeff)
        if self.encoder is not None:
            out["latent_reg"] = self.latent_weight
        if self.mean is not None:
            out["action_reg"] = self.action_weight
        return out

    def _update_keys(self, batch: TensorDictBase) -> list:
        keys = {*self.loss.actor_network.in_keys, *self.loss.critic_network.in_keys, "action",
                self.loss.tensor_keys.sample_log_prob, self.loss.tensor_keys.advantage, self.loss.tensor_keys.value_target}
        if self.encoder is not None:
            keys |= {"priv_estimate", "is_init"}
        if self.anchor is not None:
            keys |= set(self.anchor.minibatch_keys)
        return [k for k in keys if k in batch.keys(True)]

    def _adapt_lr(self, kl: float) -> None:
        lr = adaptive_kl_lr(self.lr, kl, self.cfg.desired_kl, self.cfg.lr_min)
        for group in self.optimizer.param_groups:
            group["lr"] = lr
