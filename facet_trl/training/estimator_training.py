"""The history estimator's regression, trained with truncated BPTT over rollout sequences.

Each env's ``T`` collected steps form one sequence. TorchRL's ``GRUModule`` in recurrent
mode starts it from the recurrent state stored at its first step (the state the
estimator had during collection, detached: truncated BPTT) and restarts at every
``is_init``. The loss is the mean squared error to the target (the teacher encoder's
latent, computed now and detached, or explicit observation keys), masked where
``is_init`` is set (the authors' mask: the first step of an episode has no history).

For the student an action-matching term can be added (:class:`ActionMatching`): the mean
fourth power of the difference of the frozen teacher actor's mean action on the estimate and on
the latent (the mean square of :class:`ActionMatching`'s per-step squared error; kept so, since every
documented run with ``action_weight`` > 0, the shipped student's estimator step among them, trained
with it). The latent's MSE weighs every latent direction alike; this term weighs each by how much
the teacher's action depends on it (the external force, for a compliant teacher), large errors most.

A reference term can be added too (:class:`LatentProbe`): the estimate's error read through a linear
probe of the latent onto the reference model's targets (their lead over the robot and their velocity),
fitted on each minibatch's true latents. The latent's MSE counts a small steady lead of the reference, what
makes a Kp = 0 push move the robot, as little as any other small error; this term counts it in units of
how much the targets vary.

With ``ema_rate`` > 0 the optimiser trains a copy (:attr:`EstimatorTrainer.trained`) and the
estimator that was passed in, the one the agent rolls out and saves, follows it as an
exponential moving average of its parameters (the authors' ``adapt_ema``).

With ``aggregate`` > 1 the trainer keeps the last ``aggregate - 1`` batches (the keys the
losses read) and trains on them together with the new one (DAgger's dataset aggregation over a
window). A kept sequence starts from the recurrent state the estimator had when it was
collected, as a new one does; that state is kept for the first step only (:func:`compact`): the
recurrent scan reads it there and at the resets, where it is zero.
"""

from __future__ import annotations

import copy
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.modules import GRUModule, LSTMModule, set_recurrent_mode

from facet_trl.modules.actor_critic import mean_action_on
from facet_trl.training.config import EstimatorTrainConfig
from facet_trl.training.losses import masked_mse
from facet_trl.training.ppo import NonFiniteLossError


@dataclass(frozen=True)
class Target:
    """Maps a ``[n, T]`` batch to the ``[n, T, D]`` regression target, reading ``in_keys``."""

    in_keys: tuple[str, ...]
    compute: Callable[[TensorDictBase], torch.Tensor]

    def __call__(self, td: TensorDictBase) -> torch.Tensor:
        return self.compute(td)


def latent_target(encoder: nn.Module) -> Target:
    """The teacher encoder's ``priv_latent`` for the batch, without gradients."""

    def target(td: TensorDictBase) -> torch.Tensor:
        with torch.no_grad():
            return encoder(td.select(*encoder.in_keys).clone(False))["priv_latent"]

    return Target(tuple(encoder.in_keys), target)


def explicit_target(keys: tuple[str, ...]) -> Target:
    """The concatenated observation ``keys`` (the concurrent-estimation baseline)."""

    def target(td: TensorDictBase) -> torch.Tensor:
        return torch.cat([td.get(k) for k in keys], -1)

    return Target(tuple(keys), target)


def recurrent_state_keys(module: nn.Module) -> list[str]:
    """The recurrent-state input keys of ``module``'s TorchRL GRU/LSTM modules (e.g. ``estimator_hx``)."""
    return [k for m in module.modules() if isinstance(m, (GRUModule, LSTMModule)) for k in m.in_keys[1:] if k != "is_init"]


def compact(batch: TensorDictBase, state_keys: list[str]) -> TensorDictBase:
    """``batch`` [n, T] as [n]: ``steps`` (every key but the recurrent states, [n, T]) and ``first`` (the
    states at the first step). In recurrent mode the scan reads the states there and at the ``is_init``
    steps, where a collected batch holds zeros (TorchRL's primer writes them at a reset): checked."""
    reset = batch.get("is_init").squeeze(-1)
    for key in state_keys:
        if batch.get(key)[reset].any():
            raise ValueError(f"{key!r} is not zero at an is_init step: the batch cannot be kept once per sequence")
    steps = batch.exclude(*state_keys).clone()
    first = batch.select(*state_keys)[:, 0].clone()
    return TensorDict({"steps": steps, "first": first}, batch_size=batch.shape[:1])


def expand(kept: TensorDictBase, state_keys: list[str]) -> TensorDictBase:
    """:func:`compact`'s [n, T] batch: the first step's states, zeros at the other steps."""
    steps = kept["steps"].copy()
    for key in state_keys:
        first = kept["first"].get(key)
        state = first.new_zeros(*steps.shape, *first.shape[1:])
        state[:, 0] = first
        steps.set(key, state)
    return steps


class ActionMatching:
    """The frozen copy of an actor's mean network compared on the estimate and on the target latent.

    Args:
        mean: the actor's mean module (:func:`facet_trl.modules.actor_mean`; for the student:
            the teacher's), reading ``estimate_key`` among its inputs; it is copied now and
            never trained.
        estimate_key: the input the estimate and the latent take turns in.
    """

    def __init__(self, mean: TensorDictModule, estimate_key: str = "priv_estimate"):
        self.net = copy.deepcopy(mean.module).requires_grad_(False)
        self.keys = list(mean.in_keys)
        if estimate_key not in self.keys:
            raise ValueError(f"the actor reads {self.keys}, not the estimate {estimate_key!r}")
        self.index = self.keys.index(estimate_key)

    def action(self, seq: TensorDictBase, latent: torch.Tensor) -> torch.Tensor:
        """The frozen actor's mean action ``[..., action_dim]`` on ``seq`` with ``latent`` in the estimate's place."""
        return mean_action_on(self.net, self.keys, seq, self.keys[self.index], latent)

    def __call__(self, seq: TensorDictBase, estimate: torch.Tensor, latent: torch.Tensor) -> torch.Tensor:
        """The per-step squared action error ``[..., action_dim]`` (gradients reach ``estimate`` only)."""
        with torch.no_grad():
            teacher = self.action(seq, latent)
        return (self.action(seq, estimate) - teacher).square()


class LatentProbe:
    """The estimate's error along a ridge probe of the latent onto ``quantity`` (each dimension standardised).

    Per minibatch: ``W`` = argmin ||(latent - mean) W - q||² + ridge, with ``q`` the standardised quantity over the
    valid steps (dimensions that do not vary are dropped) and ``ridge`` = ``ridge`` × the latent's mean variance;
    then the squared ``(estimate - latent) W`` averaged over dimensions (no gradient to the fit or the latent).
    """

    def __init__(self, quantity: Target, ridge: float = 1e-3):
        self.quantity, self.ridge = quantity, ridge

    @torch.no_grad()
    def fit(self, seq: TensorDictBase, latent: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """The probe ``W`` [latent_dim, D'] on the valid steps of ``seq`` (``valid`` [..., 1])."""
        rows = valid.squeeze(-1)
        x, q = latent[rows], self.quantity(seq)[rows].to(latent.dtype)
        std = q.std(0)
        keep = std > 1e-6
        if x.shape[0] < 2 or not keep.any():
            return latent.new_zeros(latent.shape[-1], 0)
        x, q = x - x.mean(0), (q[:, keep] - q[:, keep].mean(0)) / std[keep]
        gram = x.T @ x / x.shape[0]
        eye = torch.eye(gram.shape[0], dtype=gram.dtype, device=gram.device)
        return torch.linalg.solve(gram + self.ridge * gram.diagonal().mean().clamp_min(1e-12) * eye, x.T @ q / x.shape[0])

    def __call__(self, seq: TensorDictBase, estimate: torch.Tensor, latent: torch.Tensor,
                 valid: torch.Tensor) -> torch.Tensor:
        """The masked mean squared probe of ``estimate - latent`` (gradients reach ``estimate`` only)."""
        w = self.fit(seq, latent, valid)
        return masked_mse((estimate - latent.detach()) @ w, torch.zeros(()), valid)


class EstimatorTrainer:
    """Regresses ``estimator``'s ``priv_estimate`` on ``target(batch)``.

    Args:
        estimator: the recurrent estimator (:func:`facet_trl.modules.make_estimator`): trained
            in place, or with ``cfg.ema_rate`` > 0 the average of a trained copy. Copy it
            before ``torch.compile`` (an in-place compiled module's copy runs the original).
        target: maps a ``[n, T]`` batch to the ``[n, T, D]`` regression target.
        cfg: optimiser, epochs, the action-matching weight, the average's rate and the aggregation window.
        action_matching: the teacher's action comparison, weighted by ``cfg.action_weight``
            (required when that weight is positive).
        probe: the reference term, weighted by ``cfg.reference_weight`` (required when that weight is positive).
    """

    def __init__(self, estimator: nn.Module, target: Target, cfg: EstimatorTrainConfig,
                 action_matching: ActionMatching | None = None, probe: LatentProbe | None = None):
        if cfg.action_weight > 0 and action_matching is None:
            raise ValueError("estimator_training.action_weight > 0 needs the teacher actor to compare actions with")
        if cfg.reference_weight > 0 and probe is None:
            raise ValueError("estimator_training.reference_weight > 0 needs the quantity to probe the latent for")
        self.estimator, self.target, self.cfg = estimator, target, cfg
        self.trained = copy.deepcopy(estimator) if cfg.ema_rate > 0 else estimator
        self.action_matching = action_matching if cfg.action_weight > 0 else None
        self.probe = probe if cfg.reference_weight > 0 else None
        self.optimizer = torch.optim.Adam(self.trained.parameters(), lr=cfg.lr)
        matched = [] if self.action_matching is None else [
            k for i, k in enumerate(self.action_matching.keys) if i != self.action_matching.index]
        probed = [] if self.probe is None else self.probe.quantity.in_keys
        self.kept_keys = sorted({*self.trained.in_keys, "is_init", *target.in_keys, *matched, *probed}, key=str)
        self.state_keys = recurrent_state_keys(self.trained)
        self.kept: deque[TensorDictBase] = deque(maxlen=cfg.aggregate - 1)  # the previous batches (compact), oldest first

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """``cfg.epochs`` passes in minibatches of whole env sequences, each over ``batch`` [N, T] or, with
        kept batches, over N sequences drawn from it and them; then the average's step."""
        if self.trained is not self.estimator:  # the normalisers' statistics are updated on the average
            for mine, theirs in zip(self.trained.buffers(), self.estimator.buffers(), strict=True):
                mine.copy_(theirs)
        new = compact(batch.select(*self.kept_keys), self.state_keys) if self.kept.maxlen else None
        data = torch.cat([new, *self.kept], 0) if self.kept else batch  # compact: expanded per minibatch drawn
        sums: dict[str, float] = {}
        steps = 0
        for _ in range(self.cfg.epochs):
            draw = torch.randperm(data.shape[0], device=batch.device)[: batch.shape[0]]
            for envs in draw.chunk(self.cfg.minibatches):
                losses = self.losses(expand(data[envs], self.state_keys) if self.kept else data[envs])
                loss = losses["estimator_loss"]
                if not torch.isfinite(loss):
                    raise NonFiniteLossError(f"non-finite estimator loss: {float(loss)}")
                self.optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(self.trained.parameters(), self.cfg.max_grad_norm)
                self.optimizer.step()
                for key, value in losses.items():
                    sums[key] = sums.get(key, 0.0) + float(value.detach())
                steps += 1
        if self.trained is not self.estimator:
            with torch.no_grad():
                for average, trained in zip(self.estimator.parameters(), self.trained.parameters(), strict=True):
                    average.lerp_(trained, self.cfg.ema_rate)
        if new is not None:
            self.kept.append(new)
        return {key: value / steps for key, value in sums.items()}

    def kept_state(self) -> list[TensorDictBase]:
        """The kept batches (:func:`compact`), oldest first (for a checkpoint: an exact resume needs them)."""
        return [td.cpu() for td in self.kept]

    def load_kept_state(self, kept: list[TensorDictBase]) -> None:
        """Replace the kept batches with ``kept`` (:meth:`kept_state`'s list; at most ``aggregate - 1``). Full
        [n, T] batches (checkpoints written before the states were kept once per sequence) are compacted."""
        if len(kept) > (self.kept.maxlen or 0):
            raise ValueError(f"{len(kept)} kept batches, more than estimator_training.aggregate - 1 = {self.kept.maxlen}")
        device = next(self.trained.parameters()).device
        self.kept.clear()
        self.kept.extend((td if td.batch_dims == 1 else compact(td, self.state_keys)).to(device) for td in kept)

    def networks(self) -> list[nn.Module]:
        """What this trainer runs: the trained estimator and the frozen teacher actor's copy (to compile them)."""
        return [self.trained] + ([self.action_matching.net] if self.action_matching is not None else [])

    def losses(self, seq: TensorDictBase) -> dict[str, torch.Tensor]:
        """The masked losses of the ``[n, T]`` sequences ``seq``: ``estimator_loss`` (what is minimised)
        and, with action matching or the reference term, its parts ``estimator_latent_loss``,
        ``estimator_action_loss`` and ``estimator_reference_loss``."""
        inputs = seq.select(*self.trained.in_keys).clone(False)
        with set_recurrent_mode(True):
            pred = self.trained(inputs)["priv_estimate"]
        target, valid = self.target(seq), ~seq.get("is_init")
        parts = {"estimator_latent_loss": masked_mse(pred, target, valid)}
        total = parts["estimator_latent_loss"]
        if self.action_matching is not None:
            # the mean square of the squared action error: its fourth power (module docstring)
            parts["estimator_action_loss"] = masked_mse(self.action_matching(seq, pred, target), torch.zeros(()), valid)
            total = total + self.cfg.action_weight * parts["estimator_action_loss"]
        if self.probe is not None:
            parts["estimator_reference_loss"] = self.probe(seq, pred, target, valid)
            total = total + self.cfg.reference_weight * parts["estimator_reference_loss"]
        if len(parts) == 1:
            return {"estimator_loss": total}
        return {"estimator_loss": total, **parts}

    def loss(self, seq: TensorDictBase) -> torch.Tensor:
        """The minimised loss of the ``[n, T]`` sequences ``seq``."""
        return self.losses(seq)["estimator_loss"]

    @torch.no_grad()
    def evaluate(self, batch: TensorDictBase) -> float:
        """The loss on ``batch`` without updating (for monitoring)."""
        return float(self.loss(batch))
