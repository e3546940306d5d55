"""Batched MuJoCo legged-robot environments (TorchRL and gymnasium)."""

from facet_trl.envs.config import DomainRandConfig, LeggedEnvConfig
from facet_trl.envs.contact import CONTACT_PRESETS, ContactSettings
from facet_trl.envs.gym_env import LeggedGymEnv, LeggedVectorEnv, register
from facet_trl.envs.legged_core import LeggedCore
from facet_trl.envs.legged_env import LeggedEnv
from facet_trl.envs.robots import RobotCfg, get_robot, register_robot

__all__ = [
    "CONTACT_PRESETS",
    "ContactSettings",
    "DomainRandConfig",
    "LeggedCore",
    "LeggedEnv",
    "LeggedEnvConfig",
    "LeggedGymEnv",
    "LeggedVectorEnv",
    "RobotCfg",
    "get_robot",
    "register_robot",
]

register()
