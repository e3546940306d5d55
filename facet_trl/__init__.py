"""facet_trl: force-adaptive legged-robot control (FACET) with TorchRL and MuJoCo."""

from facet_trl.envs import LeggedEnv, LeggedEnvConfig

__version__ = "0.1.0"
__all__ = ["LeggedEnv", "LeggedEnvConfig", "__version__"]
