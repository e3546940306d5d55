"""``VirtualWall``: the paper's soft-collision model, a spring-damper wall ahead of each robot.

At each episode start a wall is placed ``distance`` metres ahead of the robot, normal to
its heading. While the base penetrates it by ``d > 0`` (measured along the normal) the
wall pushes the base back with ``F = -(K_w d + D_w ḋ) n`` (paper §5; the authors:
K_w = 700 N/m, D_w = 4 N·s/m), added to whatever ``ext_force`` the other transforms set.

Place it *before* ``ExternalForces`` in the ``Compose`` (inverse transforms run last to
first, so it then adds to the force that ``ExternalForces`` has just written); it acts at
the trunk's CoM. It writes ``wall/{origin,normal}`` (per-env state) and ``wall/force``
(the force applied during the step, reported in the step's ``next``).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs import Transform

from facet_trl.transforms._state import reset_ids, scatter_state


def wall_force(pos: torch.Tensor, vel: torch.Tensor, origin: torch.Tensor, normal: torch.Tensor,
               stiffness: float, damping: float) -> torch.Tensor:
    """[N, 3] wall force on bases at ``pos``/``vel`` [N, 3] for walls at ``origin`` with unit ``normal`` [N, 2]
    pointing into the wall: ``-(K d + D ḋ) n`` while the penetration ``d = (pos - origin)·n`` is positive."""
    d = ((pos[..., :2] - origin) * normal).sum(-1, keepdim=True)
    d_dot = (vel[..., :2] * normal).sum(-1, keepdim=True)
    push = torch.where(d > 0, -(stiffness * d + damping * d_dot), torch.zeros_like(d)) * normal
    return torch.cat([push, torch.zeros_like(d)], -1)


class VirtualWall(Transform):
    """A wall ``distance`` m ahead of each robot at its episode start (see module docstring)."""

    def __init__(self, distance: float = 2.0, stiffness: float = 700.0, damping: float = 4.0, prefix: str = "wall"):
        if distance < 0 or stiffness < 0 or damping < 0:
            raise ValueError("VirtualWall needs distance, stiffness and damping >= 0")
        self.distance, self.stiffness, self.damping, self.prefix = distance, stiffness, damping, prefix
        super().__init__(in_keys=["base_pos_w", "base_lin_vel_w", "base_yaw"],
                         out_keys=[(prefix, "origin"), (prefix, "normal"), (prefix, "force")],
                         in_keys_inv=[], out_keys_inv=["ext_force"])

    def _force(self, td: TensorDictBase) -> torch.Tensor:
        return wall_force(td.get("base_pos_w"), td.get("base_lin_vel_w"), td.get((self.prefix, "origin")),
                          td.get((self.prefix, "normal")), self.stiffness, self.damping)

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        force = self._force(tensordict)
        base = tensordict.get("ext_force", None)
        tensordict.set("ext_force", force if base is None else base + force)
        tensordict.set((self.prefix, "force"), force)
        return tensordict

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        for name in ("origin", "normal"):
            next_tensordict.set((self.prefix, name), tensordict.get((self.prefix, name)))
        applied = tensordict.get((self.prefix, "force"), None)
        next_tensordict.set((self.prefix, "force"), self._force(tensordict) if applied is None else applied)
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        ids = reset_ids(tensordict, tensordict_reset.batch_size, tensordict_reset.device)
        yaw = tensordict_reset.get("base_yaw")[ids, 0]
        normal = torch.stack([torch.cos(yaw), torch.sin(yaw)], -1)
        origin = tensordict_reset.get("base_pos_w")[ids, :2] + self.distance * normal
        scatter_state(tensordict, tensordict_reset, (self.prefix, "origin"), ids, origin)
        scatter_state(tensordict, tensordict_reset, (self.prefix, "normal"), ids, normal)
        scatter_state(tensordict, tensordict_reset, (self.prefix, "force"), ids, torch.zeros(len(ids), 3, device=yaw.device))
        return tensordict_reset

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        batch, device = observation_spec.shape, observation_spec.device
        for name, dim in (("origin", 2), ("normal", 2), ("force", 3)):
            observation_spec[(self.prefix, name)] = Unbounded(shape=(*batch, dim), dtype=torch.float32, device=device)
        return observation_spec
