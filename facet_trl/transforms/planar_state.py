"""``PlanarBaseState``: a legged base as the impedance model's generalised coordinates.

FACET controls the base's planar translation and yaw. This transform reads the
``LeggedEnv`` outputs and writes, under ``prefix`` (``[N, 1, 3]`` each: one body,
coordinates ``x, y, yaw``):

* ``pos`` = (x, y, yaw) of the base,
* ``vel`` = (vx, vy, yaw rate) in the world frame,
* ``force`` = (fx, fy, tau_z): the external wrench applied during the last step
  (``applied_ext_force`` / ``applied_ext_torque``, world frame), the true force that
  also drives the reference model.

Other envs provide these keys themselves (see the point-mass env in the tests), so the
impedance transforms need nothing legged.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs.transforms import Transform


class PlanarBaseState(Transform):
    """Writes ``(prefix, "pos" | "vel" | "force")`` from a legged env's base outputs."""

    def __init__(self, prefix: str = "impedance"):
        self.prefix = prefix
        super().__init__(
            in_keys=["base_pos_w", "base_yaw", "base_lin_vel_w", "base_ang_vel_w", "applied_ext_force", "applied_ext_torque"],
            out_keys=[(prefix, "pos"), (prefix, "vel"), (prefix, "force")],
        )

    def _write(self, td: TensorDictBase) -> TensorDictBase:
        pos = torch.cat([td.get("base_pos_w")[..., :2], td.get("base_yaw")], -1)
        vel = torch.cat([td.get("base_lin_vel_w")[..., :2], td.get("base_ang_vel_w")[..., 2:]], -1)
        force = torch.cat([td.get("applied_ext_force")[..., :2], td.get("applied_ext_torque")[..., 2:]], -1)
        td.set((self.prefix, "pos"), pos.unsqueeze(-2))
        td.set((self.prefix, "vel"), vel.unsqueeze(-2))
        td.set((self.prefix, "force"), force.unsqueeze(-2))
        return td

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        return self._write(next_tensordict)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._write(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        for name in ("pos", "vel", "force"):
            observation_spec[(self.prefix, name)] = Unbounded(
                shape=(*observation_spec.shape, 1, 3), dtype=torch.float32, device=observation_spec.device
            )
        return observation_spec
