"""Robot registry: ``get_robot("go2")``; add robots with :func:`register_robot`."""

from facet_trl.config import ConfigError
from facet_trl.envs.robots.base import RobotCfg, SimSettings
from facet_trl.envs.robots.go2 import GO2

_REGISTRY: dict[str, RobotCfg] = {GO2.name: GO2}


def register_robot(cfg: RobotCfg, *, overwrite: bool = False) -> None:
    """Make ``cfg`` available by name to :func:`get_robot` and env configs."""
    if cfg.name in _REGISTRY and not overwrite:
        raise ConfigError(f"robot {cfg.name!r} is already registered (pass overwrite=True to replace it)")
    _REGISTRY[cfg.name] = cfg


def get_robot(name: str) -> RobotCfg:
    """The registered robot called ``name``; an unknown name raises ConfigError listing the known ones."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ConfigError(f"unknown robot {name!r} (known: {', '.join(sorted(_REGISTRY))})") from None


def robot_names() -> list[str]:
    return sorted(_REGISTRY)


__all__ = ["GO2", "RobotCfg", "SimSettings", "get_robot", "register_robot", "robot_names"]
