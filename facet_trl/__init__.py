"""facet_trl: force-adaptive legged-robot control (FACET) with TorchRL and MuJoCo."""

import os

if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"  # headless: offscreen rendering (play --record) needs a GL backend chosen before import


from facet_trl.envs import LeggedEnv, LeggedEnvConfig
from facet_trl.facet_env import FacetEnv, FacetEnvConfig, make_facet_env, make_velocity_env

__version__ = "0.1.0"
__all__ = ["FacetEnv", "FacetEnvConfig", "LeggedEnv", "LeggedEnvConfig", "__version__", "make_facet_env", "make_velocity_env"]
