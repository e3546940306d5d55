"""gymnasium interfaces over the same batched core, for users outside TorchRL.

* :class:`LeggedVectorEnv`, a ``gymnasium.vector.VectorEnv`` of N worlds with same-step
  autoreset (a finished env is reset inside ``step``; its last observation is in
  ``info["final_obs"]``), registered as ``facet_trl/Go2-v0`` for ``gymnasium.make_vec``;
* :class:`LeggedGymEnv`, a single-world ``gymnasium.Env`` (``gymnasium.make("facet_trl/Go2-v0")``).

Observations are a ``Dict`` of every :class:`~facet_trl.envs.legged_core.LeggedCore`
output (float32 arrays, bools as ``MultiBinary``); the action is the joint action.
The external wrench is set with :meth:`LeggedVectorEnv.set_external_wrench`.
The simulation carries no task, so the reward is 0.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from facet_trl.envs.legged_core import LeggedCore
from facet_trl.envs.legged_env import coerce_config


def _single_spaces(core: LeggedCore) -> tuple[spaces.Dict, spaces.Box]:
    obs = {}
    for key, (shape, dtype) in core.output_shapes().items():
        if dtype == torch.bool:
            obs[key] = spaces.MultiBinary(shape[0])
        else:
            obs[key] = spaces.Box(-np.inf, np.inf, shape, np.float32)
    act = spaces.Box(-np.inf, np.inf, (core.robot.num_joints,), np.float32)
    return spaces.Dict(obs), act


def _numpy(out: dict[str, torch.Tensor]) -> dict[str, np.ndarray]:
    return {k: (v.numpy().astype(np.int8) if v.dtype == torch.bool else v.numpy()) for k, v in out.items()}


class LeggedVectorEnv(VectorEnv):
    """N worlds as a gymnasium vector env (same-step autoreset).

    Args:
        cfg: a :class:`~facet_trl.envs.LeggedEnvConfig` or dict; keyword overrides as for ``LeggedEnv``.
    """

    metadata: ClassVar[dict[str, Any]] = {"autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, cfg: Any = None, **overrides: Any):
        self.cfg = coerce_config(cfg, overrides)
        self.core = LeggedCore(self.cfg)
        self.num_envs = self.cfg.num_envs
        self.single_observation_space, self.single_action_space = _single_spaces(self.core)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self._force = torch.zeros(self.num_envs, 3)
        self._offset = torch.zeros(self.num_envs, 3)

    def set_external_wrench(self, force: np.ndarray, offset: np.ndarray | None = None) -> None:
        """World-frame force [N, 3] on the trunk at ``offset`` [N, 3] from its CoM, held until changed."""
        self._force = torch.as_tensor(np.asarray(force, dtype=np.float64))
        self._offset = torch.zeros(self.num_envs, 3) if offset is None else torch.as_tensor(np.asarray(offset, dtype=np.float64))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self.core.seed(seed)
        return _numpy(self.core.reset()), {}

    def step(self, actions: np.ndarray):
        out, terminated, truncated = self.core.step(torch.as_tensor(np.asarray(actions)), self._force, self._offset)
        terminated, truncated = terminated.squeeze(-1), truncated.squeeze(-1)
        done = terminated | truncated
        info: dict[str, Any] = {}
        obs = _numpy(out)
        if done.any():
            info["final_obs"] = {k: v.copy() for k, v in obs.items()}
            info["_final_obs"] = done.numpy()
            obs = _numpy(self.core.reset(done.nonzero().squeeze(-1)))
        reward = np.zeros(self.num_envs, dtype=np.float32)
        return obs, reward, terminated.numpy(), truncated.numpy(), info

    def close_extras(self, **kwargs: Any) -> None:
        self.core.close()


class LeggedGymEnv(gym.Env):
    """One world as a plain gymnasium env (``num_envs`` is forced to 1)."""

    def __init__(self, cfg: Any = None, **overrides: Any):
        overrides = {"num_threads": 0, **overrides, "num_envs": 1}
        self._vec = LeggedVectorEnv(cfg, **overrides)
        self.observation_space = self._vec.single_observation_space
        self.action_space = self._vec.single_action_space

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        obs, info = self._vec.reset(seed=seed)
        return {k: v[0] for k, v in obs.items()}, info

    def step(self, action: np.ndarray):
        out, terminated, truncated = self._vec.core.step(torch.as_tensor(np.asarray(action))[None])
        obs = {k: v[0] for k, v in _numpy(out).items()}
        return obs, 0.0, bool(terminated[0, 0]), bool(truncated[0, 0]), {}

    def close(self) -> None:
        self._vec.close()


def register() -> None:
    """Register ``facet_trl/Go2-v0`` (single world and vector entry points) with gymnasium."""
    if "facet_trl/Go2-v0" not in gym.registry:
        gym.register(
            id="facet_trl/Go2-v0",
            entry_point="facet_trl.envs.gym_env:LeggedGymEnv",
            vector_entry_point="facet_trl.envs.gym_env:LeggedVectorEnv",
            kwargs={"robot": "go2"},
            disable_env_checker=True,
        )
