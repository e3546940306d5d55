"""The typed schema of a training recipe (``recipes/*.yaml``).

A recipe is one :class:`Recipe`: which stage to train, the env (a
:class:`~facet_trl.facet_env.FacetEnvConfig`), the networks, PPO and estimator
settings, the collector and the run (iterations, checkpoints, device). Every key is
validated by :func:`facet_trl.config.from_dict`; an unknown or mistyped one is an
error that names it.

Stages:

* ``teacher``: FACET stage 1. A privileged encoder (``priv``, ``ext`` -> ``priv_latent``)
  feeds the actor; the GRU estimator learns to predict the latent from the history.
* ``student``: FACET stage 2. The actor starts as a copy of the teacher's
  (``train.teacher_checkpoint``) and reads the estimator's ``priv_estimate``; PPO
  fine-tunes it with the normalisers frozen while the estimator keeps learning.
* ``concurrent``: one stage; the estimator predicts explicit targets
  (``model.estimator.targets``) that the actor reads (paper §6 baseline).
* ``ppo``: one stage, an actor on ``model.actor_keys`` (the velocity baselines).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import torch

from facet_trl.config import ConfigError
from facet_trl.facet_env import FacetEnvConfig
from facet_trl.modules import EstimatorConfig, NetworkConfig
from facet_trl.training.ppo import PPOConfig
from facet_trl.training.precision import check_fp32_matmul

STAGES = ("teacher", "student", "concurrent", "ppo")
PRIVILEGED = ("command", "policy", "priv", "ext")


@dataclass
class ModelConfig:
    """Network shapes and inputs (defaults: the paper's sizes, see reference facts §5.1)."""

    actor: NetworkConfig = field(default_factory=lambda: NetworkConfig(hidden=(256, 256, 256)))
    critic: NetworkConfig = field(default_factory=lambda: NetworkConfig(hidden=(512, 256, 256)))
    actor_keys: tuple[str, ...] = ("command", "policy")  # observation inputs; stages add their latent
    critic_keys: tuple[str, ...] = PRIVILEGED
    init_log_std: float = 0.0
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)


@dataclass
class EstimatorTrainConfig:
    """The estimator's regression: truncated BPTT over each env's rollout sequence.

    Student only: ``action_weight`` adds the frozen teacher actor's action error (estimate
    vs latent; its mean fourth power, :mod:`facet_trl.training.estimator_training`) to the loss; ``reference_weight`` adds the estimate's error read through a linear probe
    of the latent onto the reference model's targets (:class:`~facet_trl.training.estimator_training.LatentProbe`;
    the latent target only; ``reference_quantity`` ``targets``: the targets' offsets and velocities as the teacher
    reads them, ``lag``: with the robot's own velocity taken off theirs); the first ``adapt_iterations`` iterations train the estimator
    alone (no PPO: the authors' optional adapt phase; ``adapt_iterations ==
    train.iterations`` makes the run that phase alone), and the first
    ``teacher_rollout_iterations`` of those collect with the teacher instead of the student.
    ``every``: the estimator trains on every ``every``-th batch after the adapt phase (the
    authors' later code: 2). ``ema_rate`` > 0: the optimiser trains a copy of the estimator and
    the agent's estimator (rollouts, checkpoints, export) follows it as an exponential moving
    average, ``w += ema_rate * (w_trained - w)`` after each iteration's update (the authors'
    ``adapt_ema``, 0.04); 0: the agent's estimator is the trained one. ``aggregate`` > 1: DAgger's
    dataset aggregation over a window, the estimator trains on the last ``aggregate`` batches
    (each epoch draws as many env sequences as one batch holds, uniformly from all of them, so an
    update costs the same); 1: on the current batch only. ``frozen`` (student only): the estimator is not
    trained under PPO, PPO adapts the actor to it (ROA's deployment: the policy on the estimator trained
    alongside it). With ``adapt_iterations`` 0 it is the teacher's, untrained (the other settings here are then
    unused; ``every`` > 1 still trains it on the first batch); otherwise it trains in the estimator-only phase
    alone and is held fixed, its normalisers with it, from the first PPO iteration on (its kept batches dropped).
    """

    lr: float = 5e-4
    epochs: int = 2
    minibatches: int = 4
    every: int = 1
    max_grad_norm: float = 1.0
    action_weight: float = 0.0
    reference_weight: float = 0.0
    reference_quantity: Literal["targets", "lag"] = "targets"
    adapt_iterations: int = 0
    teacher_rollout_iterations: int = 0
    ema_rate: float = 0.0
    aggregate: int = 1
    frozen: bool = False

    def __post_init__(self) -> None:
        if self.lr <= 0 or self.epochs < 1 or self.minibatches < 1 or self.every < 1 or self.aggregate < 1:
            raise ConfigError("estimator_training needs lr > 0, epochs >= 1, minibatches >= 1, every >= 1 and "
                              "aggregate >= 1")
        if not 0.0 <= self.ema_rate <= 1.0:
            raise ConfigError(f"estimator_training.ema_rate must be in [0, 1] (0: no average), got {self.ema_rate}")
        if (self.action_weight < 0 or self.reference_weight < 0 or self.adapt_iterations < 0
                or self.teacher_rollout_iterations < 0):
            raise ConfigError("estimator_training.action_weight, reference_weight, adapt_iterations and "
                              "teacher_rollout_iterations must be >= 0")
        if self.frozen and self.ema_rate > 0:
            raise ConfigError("estimator_training.frozen holds the estimator fixed under PPO: it excludes ema_rate")
        if self.teacher_rollout_iterations > self.adapt_iterations:
            raise ConfigError(f"estimator_training.teacher_rollout_iterations ({self.teacher_rollout_iterations}) "
                              f"must be <= adapt_iterations ({self.adapt_iterations}): PPO needs the student's "
                              f"own rollouts")


@dataclass
class CollectorConfig:
    """``single``: TorchRL's ``Collector`` in this process (exact resume). ``multi``:
    ``MultiSyncCollector`` over ``workers`` processes, each with ``num_envs / workers`` worlds."""

    kind: Literal["single", "multi"] = "single"
    workers: int = 2

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise ConfigError(f"collector.workers must be >= 1, got {self.workers}")


@dataclass
class EvalConfig:
    """A short deterministic check after training: ``steps`` control steps of ``num_envs`` envs
    holding a setpoint, then under one fixed velocity command (0 steps: skip)."""

    steps: int = 0
    num_envs: int = 64
    velocity: float = 1.0
    kp: float = 16.0


@dataclass
class TrainConfig:
    """The run: length, outputs, device."""

    iterations: int = 1500
    checkpoint_every: int = 50
    keep_checkpoints: bool = False  # also keep each periodic checkpoint as checkpoints/iter_NNNNNN.pt (to branch from)
    out_dir: str = "runs"
    name: str | None = None  # run folder name (default: the recipe's)
    device: str = "cpu"
    threads: int = 2  # torch intra-op threads (MuJoCo's pool size is env.env.num_threads)
    teacher_checkpoint: str | None = None  # stage ``student``: the teacher run's checkpoint
    # fine-tune: start from this checkpoint's networks and normalisers (same stage and model); fresh optimisers,
    # iteration 0 (``--resume`` is the way to continue a run exactly)
    init_checkpoint: str | None = None
    # with init_checkpoint, stage teacher: the estimator from this checkpoint instead (e.g. a student's, reading
    # other inputs); the recipe's model.estimator must be that checkpoint's
    init_estimator: str | None = None
    compile: bool = False  # torch.compile the networks (first iterations slower while it compiles)
    # fp32 matrix products during iterations: ieee (full fp32), bf16 (CPU: oneDNN with bf16 inputs), tf32 (CUDA)
    fp32_matmul: Literal["ieee", "bf16", "tf32"] = "ieee"

    def __post_init__(self) -> None:
        for name in ("iterations", "checkpoint_every", "threads"):
            if getattr(self, name) < 1:
                raise ConfigError(f"train.{name} must be >= 1, got {getattr(self, name)}")
        try:
            device = torch.device(self.device)
        except RuntimeError as err:
            raise ConfigError(f"train.device: {err}") from err
        check_fp32_matmul(self.fp32_matmul, device)


@dataclass
class Recipe:
    stage: Literal["teacher", "student", "concurrent", "ppo"] = "teacher"
    seed: int = 0  # seeds torch and the env (overrides env.seed)
    env: FacetEnvConfig = field(default_factory=FacetEnvConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    estimator_training: EstimatorTrainConfig = field(default_factory=EstimatorTrainConfig)
    collector: CollectorConfig = field(default_factory=CollectorConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    evaluation: EvalConfig = field(default_factory=EvalConfig)

    def __post_init__(self) -> None:
        if self.stage == "student" and not self.train.teacher_checkpoint:
            raise ConfigError("stage 'student' needs train.teacher_checkpoint (the teacher run's checkpoint)")
        if self.stage == "student" and self.train.init_checkpoint:
            raise ConfigError("train.init_checkpoint is for stages teacher, concurrent and ppo: a student starts "
                              "from train.teacher_checkpoint")
        if self.train.init_estimator and (self.stage != "teacher" or not self.train.init_checkpoint):
            raise ConfigError("train.init_estimator is for a teacher's fine-tune: it needs stage 'teacher' and "
                              "train.init_checkpoint")
        for key in ("latent_reg", "action_reg"):
            if getattr(self.ppo, key) > 0 and self.stage != "teacher":
                raise ConfigError(f"ppo.{key} pulls a teacher toward what its estimate tells: it is for stage "
                                  f"'teacher', not {self.stage!r}")
        if self.ppo.teacher_action_weight > 0 and self.stage != "student":
            raise ConfigError(f"ppo.teacher_action_weight pulls a student's actions toward its teacher's: it is for "
                              f"stage 'student', not {self.stage!r}")
        est = self.estimator_training
        if self.stage != "student" and (est.action_weight > 0 or est.adapt_iterations > 0):  # teacher rollouts need adapt
            raise ConfigError(f"estimator_training.action_weight and adapt_iterations are for stage 'student' "
                              f"(they compare with the teacher's actor), not {self.stage!r}")
        if self.stage != "student" and est.reference_weight > 0:
            raise ConfigError(f"estimator_training.reference_weight probes the teacher's latent a student's estimator "
                              f"learns: it is for stage 'student', not {self.stage!r}")
        if est.frozen and self.stage != "student":
            raise ConfigError(f"estimator_training.frozen keeps a teacher's estimator through a student's PPO: it is "
                              f"for stage 'student', not {self.stage!r}")
        if est.adapt_iterations > self.train.iterations:
            raise ConfigError(f"estimator_training.adapt_iterations ({est.adapt_iterations}) is more than "
                              f"train.iterations ({self.train.iterations})")
        if self.stage == "concurrent" and not self.model.estimator.targets:
            raise ConfigError("stage 'concurrent' needs model.estimator.targets (the observation keys to estimate)")
        if self.collector.kind == "multi" and self.env.env.num_envs % self.collector.workers:
            raise ConfigError(f"env.env.num_envs ({self.env.env.num_envs}) must be divisible by "
                              f"collector.workers ({self.collector.workers})")
