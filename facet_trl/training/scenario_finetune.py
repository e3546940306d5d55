"""A student's estimator fine-tuned offline on recorded scenarios, distilled to its own estimate elsewhere.

The student walks (closed loop, its own estimate, deterministic actions) through two kinds of rollouts,
``num_envs`` envs for ``seconds`` s from the reset each:

* walls met at speed: the evaluation's virtual wall (:class:`facet_trl.eval.wall.VirtualWall`) ``distance`` m
  ahead, in fixed-velocity mode with one command per rollout drawn from the ``walls`` ranges (speed, Kp, virtual
  mass); their target is the privileged latent (the teacher encoder's), what the teacher reads of the wall (with
  ``wall_target: contact`` only from each env's first contact with the wall on, the estimate it had before);
* its own training force events under the env's own random commands; there the target is, with ``distill``,
  the estimate the student had in that rollout (learning the wall without forgetting what the estimate was
  everywhere else: the Kp = 0 compliance, which every estimator fitted to the true latent lost), else the
  privileged latent too.

A copy of the estimator is trained on whole sequences (truncated nowhere: each starts at the reset) with the
estimator step's loss: the latent's MSE plus ``action_weight`` x the frozen actor's squared action error
(:class:`facet_trl.training.estimator_training.ActionMatching`), masked at the reset. The student's checkpoint
is written with the fine-tuned estimator (atomically) and ``scenario_finetune`` (this config) added, with the
loss per epoch in a CSV beside it.
"""

from __future__ import annotations

import copy
import dataclasses
import logging
import pathlib

import pandas as pd
import torch
from tensordict import TensorDict, TensorDictBase
from torch import nn
from torchrl.modules import set_recurrent_mode
from tqdm import tqdm

from facet_trl.config import ConfigError, check_range, from_dict, to_dict
from facet_trl.eval.policies import EvalPolicy, load_policy, rollout
from facet_trl.eval.wall import WallConfig, add_wall
from facet_trl.modules.actor_critic import actor_mean
from facet_trl.training.checkpoint import load_checkpoint, policy_state, save_checkpoint
from facet_trl.training.estimator_training import ActionMatching
from facet_trl.training.losses import masked_mse
from facet_trl.training.recipes import RECIPE_DIR, apply_overrides, parse_yaml
from facet_trl.training.trainer import load_agent_from
from facet_trl.transforms import FixedCommand, ImpedanceCommand

log = logging.getLogger(__name__)


@dataclasses.dataclass
class WallScenarios:
    """Walls met at speed: ``per_seed`` rollouts per seed, each with one draw of the ranges."""

    per_seed: int = 16
    speed: tuple[float, float] = (1.0, 1.5)
    kp: tuple[float, float] = (4.0, 32.0)
    masses: tuple[float, ...] = (1.0, 2.0, 4.0)
    distance: tuple[float, float] = (0.5, 2.5)
    stiffness: float = 700.0
    damping: float = 4.0

    def __post_init__(self):
        check_range("walls.speed", self.speed, 0.0)
        check_range("walls.kp", self.kp, 0.0)
        check_range("walls.distance", self.distance, 0.0)
        if self.per_seed < 0 or not self.masses or min(self.masses) <= 0:
            raise ConfigError(f"walls: per_seed must be >= 0 and masses positive, got {self.per_seed}, {self.masses}")


@dataclasses.dataclass
class ScenarioFinetuneConfig:
    """What to record and how to fine-tune (:mod:`facet_trl.training.scenario_finetune`)."""

    student: str = ""  # the student checkpoint whose estimator is fine-tuned (required)
    out: str = "runs/scenario_finetune/student.pt"
    seeds: tuple[int, ...] = (10, 11)  # walls: seed 1000 s + j; force events: 100 s + i
    walls: WallScenarios = dataclasses.field(default_factory=WallScenarios)
    force_events_per_seed: int = 16
    num_envs: int = 64
    seconds: float = 5.0
    distill: bool = True
    wall_target: str = "rollout"  # with distill: the true latent over the whole wall rollout, or from the contact on
    epochs: int = 20
    lr: float = 1.0e-4
    action_weight: float = 10.0
    minibatch: int = 64
    max_grad_norm: float = 1.0
    seed: int = 0

    def __post_init__(self):
        if not self.student:
            raise ConfigError("scenario_finetune.student: name the student checkpoint to fine-tune (student=PATH)")
        if not self.seeds or self.walls.per_seed + self.force_events_per_seed < 1:
            raise ConfigError("scenario_finetune: no rollouts (seeds, walls.per_seed, force_events_per_seed)")
        for name in ("num_envs", "epochs", "minibatch"):
            if getattr(self, name) < 1:
                raise ConfigError(f"scenario_finetune.{name} must be >= 1, got {getattr(self, name)}")
        if self.seconds <= 0 or self.lr <= 0 or self.action_weight < 0 or self.max_grad_norm <= 0:
            raise ConfigError("scenario_finetune: seconds, lr and max_grad_norm must be > 0, action_weight >= 0")
        if self.wall_target not in ("rollout", "contact"):
            raise ConfigError(f"scenario_finetune.wall_target must be 'rollout' or 'contact', got {self.wall_target!r}")


def wall_commands(cfg: WallScenarios, seed: int) -> list[tuple[int, FixedCommand, float]]:
    """The wall rollouts of ``seed``: (rollout seed, command, wall distance), one draw each from its own generator."""
    out = []
    for j in range(cfg.per_seed):
        g = torch.Generator().manual_seed(1000 * seed + j)
        speed, kp, distance = (float(lo + (hi - lo) * torch.rand((), generator=g)) for lo, hi in (cfg.speed, cfg.kp, cfg.distance))
        mass = cfg.masses[int(torch.randint(len(cfg.masses), (), generator=g))]
        out.append((1000 * seed + j, FixedCommand("velocity", kp=kp, mass=mass, velocity=(speed, 0.0)), distance))
    return out


def record(policy: EvalPolicy, path: str, cfg: ScenarioFinetuneConfig, seed: int,
           wall: tuple[FixedCommand, float] | None) -> TensorDict:
    """One rollout [num_envs, T]: the estimator's and actor's inputs, the privileged latent, the estimate the
    student had (``policy_estimate``), ``from_wall`` and ``touched`` (the wall touched by then in the rollout, also
    after a fall's reset). ``wall``: (command, distance), or None for the student's own force events under random
    commands."""
    steps = policy.steps(cfg.seconds)
    overrides = {"env": {"max_episode_steps": steps + 10}}
    if wall is None:
        overrides["forces"] = {**to_dict(policy.env_cfg.forces), "curriculum_steps": 0}
    env = policy.make_env(cfg.num_envs, overrides, seed=seed)
    try:
        if wall is not None:
            add_wall(env, WallConfig(distance=wall[1], stiffness=cfg.walls.stiffness, damping=cfg.walls.damping, seed=seed))
        agent, _, _ = load_agent_from(path, env.observation_spec, env.action_spec)
        if agent.estimator is None:
            raise ConfigError(f"{path}: not a student (it has no estimator to fine-tune)")
        agent.policy.eval()
        policy.module = agent.policy
        if wall is not None:
            env.transform_of(ImpedanceCommand).set_fixed(wall[0])
        env.set_seed(seed)
        what = "force events" if wall is None else f"wall {wall[1]:.2f} m {wall[0].velocity[0]:.2f} m/s Kp {wall[0].kp:.1f}"
        out = rollout(policy, env, steps, f"seed {seed} {what}")
        keys = {*agent.estimator.in_keys, *actor_mean(agent.actor).in_keys} - {"priv_estimate"}
        with torch.no_grad():
            latent = agent.encoder(out.select(*agent.encoder.in_keys).clone())["priv_latent"]
    finally:
        env.close()
    if wall is None:
        touched = torch.zeros((*out.shape, 1), dtype=torch.bool)
    else:
        touched = torch.linalg.vector_norm(out["next", "wall", "force"], dim=-1, keepdim=True).gt(0).cummax(1).values
    td = out.select(*keys).clone()
    td["estimator_hx"] = torch.zeros_like(td["estimator_hx"])  # every sequence starts at the reset
    td.update({"priv_latent": latent, "policy_estimate": out["priv_estimate"],
               "from_wall": torch.full((*td.shape, 1), wall is not None), "touched": touched})
    return td


def record_all(cfg: ScenarioFinetuneConfig) -> TensorDict:
    """Every rollout of ``cfg``, concatenated along the env dimension: the walls, then the force events."""
    policy = load_policy(cfg.student, "student")
    walls = [record(policy, cfg.student, cfg, s, (command, distance))
             for seed in cfg.seeds for s, command, distance in wall_commands(cfg.walls, seed)]
    events = [record(policy, cfg.student, cfg, 100 * seed + i, None)
              for seed in cfg.seeds for i in range(cfg.force_events_per_seed)]
    return torch.cat(walls + events, 0)


def targets(data: TensorDictBase, distill: bool, wall_target: str = "rollout") -> torch.Tensor:
    """The regression target: the privileged latent; with ``distill`` the recorded estimate away from the walls
    (``wall_target`` ``rollout``: outside the wall rollouts; ``contact``: before each env's first contact)."""
    if not distill:
        return data["priv_latent"]
    true = data["from_wall"] if wall_target == "rollout" else data["touched"]
    return torch.where(true, data["priv_latent"], data["policy_estimate"])


def estimate(estimator: nn.Module, seq: TensorDictBase) -> torch.Tensor:
    with set_recurrent_mode(True):
        return estimator(seq.select(*estimator.in_keys).clone(False))["priv_estimate"]


def finetune(estimator: nn.Module, matching: ActionMatching, data: TensorDictBase,
             cfg: ScenarioFinetuneConfig) -> pd.DataFrame:
    """Train ``estimator`` in place on ``data`` [n, T]; one row per epoch: the mean losses."""
    optimizer = torch.optim.Adam(estimator.parameters(), lr=cfg.lr)
    target = targets(data, cfg.distill, cfg.wall_target)
    rows = []
    for epoch in tqdm(range(cfg.epochs), desc="fine-tune", unit="epoch", disable=None):
        sums = {"loss": 0.0, "latent_loss": 0.0, "action_loss": 0.0}
        order = torch.randperm(data.shape[0]).split(cfg.minibatch)
        for idx in order:
            seq, goal = data[idx], target[idx]
            valid = ~seq["is_init"]
            pred = estimate(estimator, seq)
            latent_loss = masked_mse(pred, goal, valid)
            with torch.no_grad():
                goal_action = matching.action(seq, goal)
            action_loss = masked_mse(matching.action(seq, pred), goal_action, valid)
            loss = latent_loss + cfg.action_weight * action_loss
            if not torch.isfinite(loss):
                raise FloatingPointError(f"non-finite fine-tune loss {float(loss)} in epoch {epoch + 1}")
            optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(estimator.parameters(), cfg.max_grad_norm)
            optimizer.step()
            for key, value in (("loss", loss), ("latent_loss", latent_loss), ("action_loss", action_loss)):
                sums[key] += float(value.detach()) / len(order)
        rows.append({"epoch": epoch + 1, **sums})
        log.info("epoch %d/%d: loss %.4f (latent %.4f, action %.4f)", epoch + 1, cfg.epochs, *sums.values())
    return pd.DataFrame(rows)


def load_finetune_config(name: str | pathlib.Path, overrides: list[str] | None = None) -> ScenarioFinetuneConfig:
    """The validated config ``name`` (a YAML path, or ``recipes/finetune/NAME.yaml``) with ``overrides`` applied."""
    path = pathlib.Path(name)
    if not path.is_file():
        path = RECIPE_DIR / "finetune" / f"{name}.yaml"
        if not path.is_file():
            known = ", ".join(sorted(p.stem for p in (RECIPE_DIR / "finetune").glob("*.yaml")))
            raise ConfigError(f"unknown fine-tune config {str(name)!r} (known: {known}; or a YAML path)")
    data = parse_yaml(path.read_text()) or {}
    return from_dict(ScenarioFinetuneConfig, apply_overrides(data, overrides or []))


def run_scenario_finetune(cfg: ScenarioFinetuneConfig) -> pathlib.Path:
    """Record, fine-tune and write ``cfg.out`` (the student's policy checkpoint with the new estimator) and
    its ``.csv`` of losses per epoch."""
    state = policy_state(load_checkpoint(cfg.student))
    torch.manual_seed(cfg.seed)
    data = record_all(cfg)
    log.info("%d sequences of %d steps recorded (%d at walls)", data.shape[0], data.shape[1],
             int(data["from_wall"][:, 0].sum()))
    probe = load_policy(cfg.student, "student").make_env(1, {}, seed=0)
    agent, _, _ = load_agent_from(cfg.student, probe.observation_spec, probe.action_spec)
    probe.close()
    estimator = copy.deepcopy(agent.estimator)
    torch.manual_seed(cfg.seed)
    losses = finetune(estimator, ActionMatching(actor_mean(agent.actor)), data, cfg)
    state["modules"]["estimator"] = estimator.state_dict()
    state["scenario_finetune"] = to_dict(cfg)
    out = save_checkpoint(cfg.out, state)
    losses.to_csv(out.with_suffix(".csv"), index=False)
    return out
