"""A small batched planar body (x, y, yaw) as a TorchRL env: the impedance transforms' second host."""

from __future__ import annotations

import torch
from tensordict import TensorDict
from torchrl.data import Composite, Unbounded
from torchrl.envs import EnvBase


class PointMassEnv(EnvBase):
    """N planar bodies; the action is their acceleration (x, y, yaw), integrated with
    semi-implicit Euler; a constant generalised external force ``ext`` acts on them."""

    batch_locked = True

    def __init__(self, num_envs: int = 4, dt: float = 0.02, mass: float = 1.0, ext: tuple[float, float, float] = (0.0, 0.0, 0.0)):
        super().__init__(batch_size=torch.Size([num_envs]))
        self.dt, self.mass = dt, mass
        self.ext = torch.tensor(ext).expand(num_envs, 1, 3)
        self.pos = torch.zeros(num_envs, 1, 3)
        self.vel = torch.zeros(num_envs, 1, 3)
        n = num_envs
        self.observation_spec = Composite(
            impedance=Composite(
                pos=Unbounded((n, 1, 3)), vel=Unbounded((n, 1, 3)), force=Unbounded((n, 1, 3)), shape=(n,)
            ),
            body_vel=Unbounded((n, 3)),
            shape=(n,),
        )
        self.action_spec = Unbounded((n, 3))
        self.reward_spec = Unbounded((n, 1))

    def _out(self) -> TensorDict:
        n = self.batch_size[0]
        return TensorDict(
            {("impedance", "pos"): self.pos.clone(), ("impedance", "vel"): self.vel.clone(),
             ("impedance", "force"): self.ext.clone(), "body_vel": self.vel[:, 0].clone(), "done": torch.zeros(n, 1, dtype=torch.bool),
             "terminated": torch.zeros(n, 1, dtype=torch.bool)},
            batch_size=self.batch_size,
        )

    def _reset(self, tensordict=None, **kwargs):
        mask = torch.ones(self.batch_size, dtype=torch.bool)
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict["_reset"].reshape(-1)
        start = torch.randn(self.batch_size[0], 1, 3) * 0.1
        self.pos = torch.where(mask[:, None, None], start, self.pos)
        self.vel = torch.where(mask[:, None, None], 0.0, self.vel)
        return self._out()

    def _step(self, tensordict):
        acc = tensordict["action"].unsqueeze(1) + self.ext / self.mass
        self.vel = self.vel + acc * self.dt
        self.pos = self.pos + self.vel * self.dt
        out = self._out()
        out["reward"] = torch.zeros(self.batch_size[0], 1)
        return out

    def _set_seed(self, seed):
        torch.manual_seed(seed)
