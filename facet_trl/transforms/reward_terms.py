"""Reward terms: small pure functions of a step's tensordict, each returning ``[N]``.

A term is registered with the keys it reads (checked when the reward transform is
attached to an env) and its default parameters. Signs are part of the term
(penalties are negative), weights are positive, as in the paper's Table 4.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import torch
from tensordict import TensorDictBase

from facet_trl.math import wrap_to_pi
from facet_trl.transforms.impedance_command import oscillator_features

TermFn = Callable[..., torch.Tensor]


@dataclass(frozen=True)
class RewardTerm:
    fn: TermFn
    keys: tuple[Any, ...]
    defaults: dict[str, Any] = field(default_factory=dict)


TERMS: dict[str, RewardTerm] = {}


def term(*keys: Any, **defaults: Any) -> Callable[[TermFn], TermFn]:
    def register(fn: TermFn) -> TermFn:
        TERMS[fn.__name__] = RewardTerm(fn, keys, defaults)
        return fn

    return register


IMP = "impedance"


def _tracking(err2: torch.Tensor, sigma: float, quadratic: float) -> torch.Tensor:
    """``exp(-e/sigma) - quadratic * e``, averaged over the start-time targets (dim 1)."""
    return (torch.exp(-err2 / sigma) - quadratic * err2).mean(1)


# --- impedance tracking (paper Eq. 5 and Table 4) --------------------------------------
@term((IMP, "ref_pos"), (IMP, "pos"), sigma=0.25)
def impedance_pos(td: TensorDictBase, sigma: float) -> torch.Tensor:
    err = td.get((IMP, "ref_pos"))[..., 0, :2] - td.get((IMP, "pos")).unsqueeze(1)[..., 0, :2]
    return _tracking(err.square().sum(-1), sigma, 0.0)


@term((IMP, "ref_vel"), (IMP, "vel"), sigma=0.25, quadratic=0.5)
def impedance_vel(td: TensorDictBase, sigma: float, quadratic: float) -> torch.Tensor:
    err = td.get((IMP, "ref_vel"))[..., 0, :2] - td.get((IMP, "vel")).unsqueeze(1)[..., 0, :2]
    return _tracking(err.square().sum(-1), sigma, quadratic)


@term((IMP, "ref_pos"), (IMP, "pos"), sigma=0.25)
def impedance_yaw_pos(td: TensorDictBase, sigma: float) -> torch.Tensor:
    err = wrap_to_pi(td.get((IMP, "ref_pos"))[..., 0, 2] - td.get((IMP, "pos"))[..., 0, 2].unsqueeze(1))
    return _tracking(err.square(), sigma, 0.0)


@term((IMP, "ref_vel"), (IMP, "vel"), sigma=0.25, quadratic=0.5)
def impedance_yaw_vel(td: TensorDictBase, sigma: float, quadratic: float) -> torch.Tensor:
    err = td.get((IMP, "ref_vel"))[..., 0, 2] - td.get((IMP, "vel"))[..., 0, 2].unsqueeze(1)
    return _tracking(err.square(), sigma, quadratic)


@term((IMP, "ref_acc"), "base_lin_acc_w", sigma=2.0)
def impedance_acc(td: TensorDictBase, sigma: float) -> torch.Tensor:
    err = td.get((IMP, "ref_acc"))[..., 0, :2] - td.get("base_lin_acc_w")[..., :2]
    return torch.exp(-err.square().sum(-1) / sigma)


# --- velocity tracking (baselines) ------------------------------------------------------
@term("command_vel", "base_lin_vel_b", sigma=0.25, quadratic=0.0)
def track_lin_vel_xy(td: TensorDictBase, sigma: float, quadratic: float) -> torch.Tensor:
    """``exp(-e/sigma) - quadratic * e`` (legged_gym: no quadratic cost; the paper adds one to its
    velocity terms because the exponential alone saturates at the large errors of early training)."""
    err2 = (td.get("command_vel")[..., :2] - td.get("base_lin_vel_b")[..., :2]).square().sum(-1)
    return torch.exp(-err2 / sigma) - quadratic * err2


@term("command_vel", "base_ang_vel_w", sigma=0.25, gain=1.0, max_rate=2.0)
def track_yaw_rate(td: TensorDictBase, sigma: float, gain: float, max_rate: float) -> torch.Tensor:
    """Yaw rate towards ``gain * heading error`` (the velocity command's third entry)."""
    target = (gain * td.get("command_vel")[..., 2]).clamp(-max_rate, max_rate)
    return torch.exp(-(target - td.get("base_ang_vel_w")[..., 2]).square() / sigma)


# --- regularisers -------------------------------------------------------------------------
@term("base_ang_vel_b")
def angvel_xy_l2(td: TensorDictBase) -> torch.Tensor:
    return -td.get("base_ang_vel_b")[..., :2].square().sum(-1)


@term("base_lin_vel_b")
def linvel_z_l2(td: TensorDictBase) -> torch.Tensor:
    return -td.get("base_lin_vel_b")[..., 2].square()


@term("base_height", target=0.35)
def base_height_l1(td: TensorDictBase, target: float) -> torch.Tensor:
    return -(td.get("base_height")[..., 0] - target).abs()


@term("joint_torque", "joint_vel")
def energy_l1(td: TensorDictBase) -> torch.Tensor:
    return -(td.get("joint_torque") * td.get("joint_vel")).abs().sum(-1)


@term("joint_acc")
def joint_acc_l2(td: TensorDictBase) -> torch.Tensor:
    return -td.get("joint_acc").square().sum(-1)


@term("joint_torque")
def joint_torques_l2(td: TensorDictBase) -> torch.Tensor:
    return -td.get("joint_torque").square().sum(-1)


@term("base_height")
def survival(td: TensorDictBase) -> torch.Tensor:
    return torch.ones_like(td.get("base_height")[..., 0])


@term("last_action", "prev_action")
def action_rate_l2(td: TensorDictBase) -> torch.Tensor:
    return -(td.get("last_action") - td.get("prev_action")).square().sum(-1)


@term("feet_first_contact", "feet_last_air_time", threshold=0.3)
def feet_air_time(td: TensorDictBase, threshold: float) -> torch.Tensor:
    """Paper: sum over feet of max(0, t_air - threshold), paid at touchdown."""
    air = (td.get("feet_last_air_time") - threshold).clamp_min(0.0)
    return (air * td.get("feet_first_contact")).sum(-1)


@term("undesired_contact")
def undesired_contact(td: TensorDictBase) -> torch.Tensor:
    return -td.get("undesired_contact").to(torch.float32).sum(-1)


@term("feet_height", "feet_contact_force_w", (IMP, "step"), dt=0.02, omega=12.566370614359172,
      phase=(3.141592653589793, 0.0, 0.0, 3.141592653589793), weight=149.0, max_height=0.08, max_load=0.4)
def oscillator(td: TensorDictBase, dt: float, omega: float, phase: tuple[float, ...], weight: float,
               max_height: float, max_load: float) -> torch.Tensor:
    """Gait-oscillator reward: lift swing feet (sin phi > 0), load stance feet (sin phi < 0)."""
    sin_phi = oscillator_features(td.get((IMP, "step")), dt, omega, torch.tensor(phase, device=td.device))[..., :4]
    height = td.get("feet_height").clamp(max=max_height)
    load = (torch.linalg.vector_norm(td.get("feet_contact_force_w"), dim=-1) / weight).clamp(max=max_load)
    return ((height - load) * sin_phi).sum(-1)


# --- the paper's sets ----------------------------------------------------------------------
REGULARISERS = {
    "angvel_xy_l2": 0.02,
    "linvel_z_l2": 2.0,
    "base_height_l1": 2.0,
    "energy_l1": 2e-4,
    "joint_acc_l2": 2.5e-7,
    "joint_torques_l2": 2e-4,
    "survival": 1.0,
    "action_rate_l2": 0.01,
    "feet_air_time": 0.4,
    "undesired_contact": 2.0,
}
FACET_WEIGHTS = {
    "impedance_yaw_pos": 0.75,
    "impedance_yaw_vel": 1.0,
    "impedance_pos": 0.75,
    "impedance_vel": 1.5,
    **REGULARISERS,
}
VELOCITY_WEIGHTS = {"track_lin_vel_xy": 1.5, "track_yaw_rate": 0.75, **REGULARISERS}
