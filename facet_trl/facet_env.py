"""Build the FACET training env (and the velocity-tracking baseline env) from one config.

Example:
    >>> from facet_trl import make_facet_env
    >>> env = make_facet_env({"env": {"num_envs": 64}, "forces": {"impulse_prob": 0.01}})  # doctest: +SKIP
    >>> env.rollout(5)["next", "reward_terms", "impedance_vel"].shape                   # doctest: +SKIP
    torch.Size([64, 5, 1])

The stack, in order: ``LeggedEnv`` → ``PlanarBaseState`` → ``ImpedanceCommand`` →
``ExternalForces`` → ``ImpedanceReference`` → ``FacetRewards`` → ``ObservationGroups``.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass, field
from typing import Any, Literal, TypeVar

from torchrl.envs import Compose, TransformedEnv

from facet_trl.config import from_dict
from facet_trl.envs.config import LeggedEnvConfig
from facet_trl.envs.legged_env import LeggedEnv
from facet_trl.transforms import (
    FACET_WEIGHTS,
    VELOCITY_WEIGHTS,
    ExternalForces,
    ExternalForcesConfig,
    FacetRewards,
    ImpedanceCommand,
    ImpedanceCommandConfig,
    ImpedanceReference,
    ObservationConfig,
    ObservationGroups,
    PlanarBaseState,
)


@dataclass
class ReferenceConfig:
    """Reference model: start times (a preset name or offsets in control steps; 0 = episode
    start) and the authors' optional limits (off by default)."""

    start_times: str | list[int] = "smoothed"
    max_speed: float | None = None
    force_saturation: float | None = None


@dataclass
class RewardsConfig:
    """Reward terms ``{name: weight | {weight, **params}}``; None: the task's default set.
    ``extra_terms`` are added to (or replace entries of) that set (e.g. the acceleration ablation)."""

    terms: dict[str, Any] | None = None
    extra_terms: dict[str, Any] = field(default_factory=dict)
    clip_min: float | None = None


@dataclass
class FacetEnvConfig:
    task: Literal["facet", "velocity"] = "facet"
    seed: int = 0
    env: LeggedEnvConfig = field(default_factory=LeggedEnvConfig)
    command: ImpedanceCommandConfig = field(default_factory=ImpedanceCommandConfig)
    forces: ExternalForcesConfig = field(default_factory=ExternalForcesConfig)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    rewards: RewardsConfig = field(default_factory=RewardsConfig)
    observations: ObservationConfig = field(default_factory=ObservationConfig)


VELOCITY_DEFAULTS: dict[str, Any] = {
    "task": "velocity",
    "command": {"mode_probs": [0.0, 1.0, 0.0]},  # always fixed-velocity commands
}


def _merge(base: dict[str, Any], update: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in update.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


T = TypeVar("T")


class FacetEnv(TransformedEnv):
    """A ``TransformedEnv`` whose ``set_seed`` also seeds the transforms' generators
    (TorchRL's seeds only the base env), so one seed fixes commands, forces and noise too."""

    def set_seed(self, seed: int | None = None, static_seed: bool = False) -> int | None:
        out = super().set_seed(seed, static_seed=static_seed)
        if seed is not None:
            for k, transform in enumerate(self.transform, start=1):
                if hasattr(transform, "seed"):
                    transform.seed(int(seed) + k)
        return out

    def index_of(self, cls: type) -> int:
        """Position of the first transform of type ``cls`` (ValueError naming it if there is none)."""
        for k, transform in enumerate(self.transform):
            if isinstance(transform, cls):
                return k
        raise ValueError(f"the env has no {cls.__name__} transform")

    def transform_of(self, cls: type[T]) -> T:
        """The first transform of type ``cls`` (ValueError naming it if there is none)."""
        return self.transform[self.index_of(cls)]


def make_facet_env(cfg: FacetEnvConfig | dict[str, Any] | None = None) -> FacetEnv:
    """The FACET env of ``cfg`` (a :class:`FacetEnvConfig` or its dict/YAML form, validated)."""
    if not isinstance(cfg, FacetEnvConfig):
        cfg = from_dict(FacetEnvConfig, cfg or {})
    base = LeggedEnv(cfg.env)
    weight = base.core.total_mass * 9.81
    observations = dataclasses.replace(cfg.observations, ext_force_scale=weight, ext_torque_scale=base.core.trunk_inertia)
    terms = cfg.rewards.terms if cfg.rewards.terms is not None else (FACET_WEIGHTS if cfg.task == "facet" else VELOCITY_WEIGHTS)
    terms = {**terms, **cfg.rewards.extra_terms}
    reference = cfg.reference
    env = FacetEnv(
        base,
        Compose(
            PlanarBaseState(),
            ImpedanceCommand(cfg.command, dt=base.dt),
            ExternalForces(cfg.forces, dt=base.dt),
            ImpedanceReference(reference.start_times, dt=base.dt, max_speed=reference.max_speed,
                               force_saturation=reference.force_saturation),
            FacetRewards(terms, clip_min=cfg.rewards.clip_min),
            ObservationGroups(observations),
        ),
    )
    env.set_seed(cfg.seed)
    _ = env.observation_spec  # build the specs now: a missing input fails here, naming its term
    return env


def make_velocity_env(cfg: dict[str, Any] | None = None) -> FacetEnv:
    """The velocity-tracking baseline env: fixed-velocity commands and velocity rewards by default."""
    return make_facet_env(_merge(VELOCITY_DEFAULTS, cfg or {}))
