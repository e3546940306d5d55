"""``LeggedEnv``: the batched MuJoCo legged robot as a TorchRL environment.

Example:
    >>> from facet_trl.envs import LeggedEnv
    >>> env = LeggedEnv(num_envs=4)             # doctest: +SKIP
    >>> td = env.rollout(10)                    # doctest: +SKIP
    >>> td["next", "base_pos_w"].shape          # doctest: +SKIP
    torch.Size([4, 10, 3])

Input keys: ``action`` [N, J] and, optionally, an external wrench on the trunk:
``ext_force`` [N, 3] (world frame, N) applied at ``ext_force_offset`` [N, 3] (world
frame, m, from the trunk's centre of mass). Both are part of the state spec and
default to zero, so policies that know nothing of forces need not provide them; a
transform (e.g. ``facet_trl.transforms.ExternalForces``) writes them before each step.

The env carries no task: its ``reward`` is zero; reward transforms write it.
See :class:`~facet_trl.envs.legged_core.LeggedCore` for the conventions of every output.
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Binary, Composite, Unbounded
from torchrl.envs import EnvBase

from facet_trl.config import ConfigError, from_dict
from facet_trl.envs.config import LeggedEnvConfig
from facet_trl.envs.legged_core import LeggedCore


def coerce_config(cfg: LeggedEnvConfig | dict[str, Any] | None, overrides: dict[str, Any]) -> LeggedEnvConfig:
    """A validated :class:`LeggedEnvConfig` from a config, a dict, and keyword overrides."""
    if isinstance(cfg, LeggedEnvConfig):
        if overrides:
            raise ConfigError("pass either a LeggedEnvConfig or keyword overrides, not both")
        return cfg
    data = dict(cfg or {})
    data.update(overrides)
    return from_dict(LeggedEnvConfig, data)


class LeggedEnv(EnvBase):
    """N legged robots (batch size ``[num_envs]``) on flat ground; see the module docstring.

    Args:
        cfg: a :class:`LeggedEnvConfig` or a dict of its fields (validated).
        **overrides: fields of :class:`LeggedEnvConfig`, e.g. ``num_envs=1024``.
    """

    batch_locked = True

    def __init__(self, cfg: LeggedEnvConfig | dict[str, Any] | None = None, **overrides: Any):
        self.cfg = coerce_config(cfg, overrides)
        super().__init__(device=torch.device(self.cfg.device), batch_size=torch.Size([self.cfg.num_envs]))
        self.core = LeggedCore(self.cfg)
        self._make_specs()

    @property
    def robot(self):
        return self.core.robot

    @property
    def dt(self) -> float:
        """Control period (s)."""
        return self.core.dt

    @property
    def divergence_count(self) -> int:
        """Worlds reset because their physics diverged, since construction."""
        return self.core.divergence_count

    def _make_specs(self) -> None:
        n = self.cfg.num_envs
        obs = {}
        for key, (shape, dtype) in self.core.output_shapes().items():
            if dtype == torch.bool:
                obs[key] = Binary(n=shape[-1], shape=(n, *shape), dtype=torch.bool, device=self.device)
            else:
                obs[key] = Unbounded(shape=(n, *shape), dtype=dtype, device=self.device)
        self.observation_spec = Composite(obs, shape=(n,), device=self.device)
        self.action_spec = Unbounded(shape=(n, self.robot.num_joints), dtype=torch.float32, device=self.device)
        self.state_spec = Composite(
            ext_force=Unbounded(shape=(n, 3), dtype=torch.float32, device=self.device),
            ext_force_offset=Unbounded(shape=(n, 3), dtype=torch.float32, device=self.device),
            shape=(n,),
            device=self.device,
        )
        self.reward_spec = Unbounded(shape=(n, 1), dtype=torch.float32, device=self.device)
        self.done_spec = Composite(
            done=Binary(n=1, shape=(n, 1), dtype=torch.bool, device=self.device),
            terminated=Binary(n=1, shape=(n, 1), dtype=torch.bool, device=self.device),
            truncated=Binary(n=1, shape=(n, 1), dtype=torch.bool, device=self.device),
            shape=(n,),
            device=self.device,
        )

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        ids = None
        if tensordict is not None and "_reset" in tensordict.keys():
            ids = tensordict.get("_reset").reshape(self.cfg.num_envs).nonzero().squeeze(-1).cpu()
        out = self.core.reset(ids)
        n = self.cfg.num_envs
        zeros3 = torch.zeros(n, 3, device=self.device)
        done = torch.zeros(n, 1, dtype=torch.bool, device=self.device)
        return TensorDict(
            {**out, "ext_force": zeros3, "ext_force_offset": zeros3.clone(), "done": done, "terminated": done.clone(),
             "truncated": done.clone()},
            batch_size=self.batch_size,
            device=self.device,
        )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        out, terminated, truncated = self.core.step(
            tensordict.get("action"), tensordict.get("ext_force", None), tensordict.get("ext_force_offset", None)
        )
        out["reward"] = torch.zeros(self.cfg.num_envs, 1, device=self.device)
        out["terminated"] = terminated
        out["truncated"] = truncated
        out["done"] = terminated | truncated
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    def snapshot(self) -> dict:
        """The simulation's full state (see :meth:`LeggedCore.snapshot`)."""
        return self.core.snapshot()

    def restore(self, snap: dict) -> None:
        self.core.restore(snap)

    def _set_seed(self, seed: int | None) -> None:
        self.core.seed(0 if seed is None else int(seed))

    def close(self, *, raise_if_closed: bool = True) -> None:
        self.core.close()
        super().close(raise_if_closed=raise_if_closed)
