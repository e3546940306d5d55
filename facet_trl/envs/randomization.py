"""Domain randomisation: batched sampling of per-episode parameters, written into per-world models.

Sampling is vectorised over the reset envs (one torch generator, so seeding fixes it);
writing model fields is a short loop over the *reset* worlds only (a few numpy slice
assignments each), never over all worlds per step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
import torch

from facet_trl.envs.config import DomainRandConfig
from facet_trl.envs.model_builder import ModelIndex
from facet_trl.envs.robots.base import RobotCfg


@dataclass
class EpisodeParams:
    """Per-env parameters of one episode (first dim = number of reset envs)."""

    kp_scale: torch.Tensor  # [n]
    kd_scale: torch.Tensor  # [n]
    armature: torch.Tensor  # [n]
    foot_friction: torch.Tensor  # [n]
    foot_restitution: torch.Tensor  # [n]
    body_mass_scale: torch.Tensor  # [n, num robot bodies]
    joint_offset: torch.Tensor  # [n, J]
    action_delay: torch.Tensor  # [n] int64, physics substeps
    action_alpha: torch.Tensor  # [n]
    init_joint_pos_scale: torch.Tensor  # [n, J]


def _uniform(gen: torch.Generator, lo: float, hi: float, shape: tuple[int, ...]) -> torch.Tensor:
    return lo + (hi - lo) * torch.rand(shape, generator=gen, dtype=torch.float64)


def sample_episode_params(
    cfg: DomainRandConfig, robot: RobotCfg, nominal_alpha: float, num_bodies: int, n: int, gen: torch.Generator
) -> EpisodeParams:
    """Draw the parameters of ``n`` new episodes; inactive terms take their nominal value."""

    def draw(name: str, nominal: float, shape: tuple[int, ...]) -> torch.Tensor:
        if not cfg.active(name):
            return torch.full(shape, nominal, dtype=torch.float64)
        lo, hi = getattr(cfg, name)
        return _uniform(gen, lo, hi, shape)

    j = robot.num_joints
    if cfg.active("action_delay"):
        lo, hi = cfg.action_delay
        delay = torch.randint(lo, hi + 1, (n,), generator=gen)
    else:
        delay = torch.zeros(n, dtype=torch.int64)
    return EpisodeParams(
        kp_scale=draw("kp_scale", 1.0, (n,)),
        kd_scale=draw("kd_scale", 1.0, (n,)),
        armature=draw("armature", robot.sim.joint_armature, (n,)),
        foot_friction=draw("foot_friction", robot.sim.foot_friction, (n,)),
        foot_restitution=draw("foot_restitution", 0.0, (n,)),
        body_mass_scale=draw("body_mass_scale", 1.0, (n, num_bodies)),
        joint_offset=draw("joint_offset", 0.0, (n, j)),
        action_delay=delay,
        action_alpha=draw("action_alpha", nominal_alpha, (n,)),
        init_joint_pos_scale=draw("init_joint_pos_scale", 1.0, (n, j)),
    )


def restitution_to_damping_ratio(e: np.ndarray) -> np.ndarray:
    """Damping ratio of a linear contact spring whose impact restitution coefficient is ``e``."""
    log_e = np.log(np.clip(e, 1e-6, 1.0))
    return np.where(e <= 1e-6, 1.0, -log_e / np.sqrt(math.pi**2 + log_e**2))


class ModelRandomizer:
    """Writes :class:`EpisodeParams` into the per-world models of a :class:`BatchedSim`."""

    def __init__(self, nominal: mujoco.MjModel, index: ModelIndex, robot: RobotCfg):
        self.index = index
        self.kp = np.asarray(robot.kp)
        self.kd = np.asarray(robot.kd)
        self.bodies = index.robot_bodies
        self.mass0 = nominal.body_mass.copy()
        self.inertia0 = nominal.body_inertia.copy()
        self.parent = nominal.body_parentid.copy()
        self.solref0 = nominal.geom_solref[index.foot_geoms].copy()

    def apply(self, models: list[mujoco.MjModel], worlds: np.ndarray, p: EpisodeParams) -> None:
        idx = self.index
        mass = np.tile(self.mass0, (len(worlds), 1))
        mass[:, self.bodies] *= p.body_mass_scale.numpy()
        subtree = mass.copy()
        for b in range(len(self.parent) - 1, 0, -1):  # children have larger ids than parents
            subtree[:, self.parent[b]] += subtree[:, b]
        inertia_scale = mass / np.maximum(self.mass0, 1e-12)
        zeta = restitution_to_damping_ratio(p.foot_restitution.numpy())
        kp = self.kp[None] * p.kp_scale.numpy()[:, None]
        kd = self.kd[None] * p.kd_scale.numpy()[:, None]
        friction = p.foot_friction.numpy()
        armature = p.armature.numpy()
        for k, w in enumerate(worlds):
            m = models[w]
            m.actuator_gainprm[:, 0] = kp[k]
            m.actuator_biasprm[:, 1] = -kp[k]
            m.actuator_biasprm[:, 2] = -kd[k]
            m.dof_armature[idx.joint_dof] = armature[k]
            m.geom_friction[idx.foot_geoms, 0] = friction[k]
            m.geom_solref[idx.foot_geoms, 0] = self.solref0[:, 0]
            m.geom_solref[idx.foot_geoms, 1] = zeta[k]
            m.body_mass[:] = mass[k]
            m.body_subtreemass[:] = subtree[k]
            m.body_inertia[:] = self.inertia0 * inertia_scale[k][:, None]
