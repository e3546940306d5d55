"""facet_trl: force-adaptive legged-robot control (FACET) with TorchRL and MuJoCo."""

from facet_trl.envs import LeggedEnv, LeggedEnvConfig
from facet_trl.facet_env import FacetEnv, FacetEnvConfig, make_facet_env, make_velocity_env

__version__ = "0.1.0"
__all__ = ["FacetEnv", "FacetEnvConfig", "LeggedEnv", "LeggedEnvConfig", "__version__", "make_facet_env", "make_velocity_env"]
