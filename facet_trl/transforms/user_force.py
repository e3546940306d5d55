"""``UserForce``: a force set from outside (a viewer's mouse drag, a script) entering as an external force.

It adds :attr:`force` ([N, 3], world frame, at the trunk's CoM) to ``ext_force``, so
the robot, the reference model and the observations see it exactly as any other
external force (they read the applied force back from the physics). Like
:class:`~facet_trl.transforms.virtual_wall.VirtualWall`, place it before
``ExternalForces`` in the ``Compose``.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.envs import Transform


class UserForce(Transform):
    def __init__(self, num_envs: int):
        super().__init__(in_keys=[], out_keys=[], in_keys_inv=[], out_keys_inv=["ext_force"])
        self.force = torch.zeros(num_envs, 3)

    def set(self, force: torch.Tensor) -> None:
        """The force [N, 3] (or [3], for every env) to apply from the next step on."""
        self.force = torch.as_tensor(force, dtype=torch.float32).expand_as(self.force).clone()

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        force = self.force.to(tensordict.device)
        base = tensordict.get("ext_force", None)
        tensordict.set("ext_force", force if base is None else base + force)
        return tensordict
