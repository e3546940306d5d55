"""The impedance reference model as small pure batched functions.

Generalised coordinates: the last dimension D indexes the controlled degrees of freedom,
``(x, y, yaw)`` for a legged base; which of them are angles is given by a boolean mask
(angle errors are wrapped to [-pi, pi)). Every function broadcasts over leading dims, so
the same code integrates any number of envs, start-time lanes and reference bodies.

The reference dynamics (paper Eq. 2), per dimension::

    m * a = F_spring + Kd * (0 - v) + f_ext
    F_spring = Kp * (x_des - x)            (fixed-position and compliant modes; Kp = 0 when compliant)
    F_spring = Kd * v_target               (fixed-velocity mode: the setpoint rides at x + (Kd/Kp) v_target)

integrated with semi-implicit (symplectic) Euler, ``v += a dt; x += v dt``, the FACET
authors' choice: first-order accurate in dt.
"""

from __future__ import annotations

import torch

from facet_trl.math import wrap_to_pi


def critical_damping(kp: torch.Tensor, ratio: float) -> torch.Tensor:
    """``Kd = ratio * sqrt(Kp)`` (paper: 2.0, the authors' code: 1.8)."""
    return ratio * torch.sqrt(kp.clamp_min(0.0))


def position_error(target: torch.Tensor, pos: torch.Tensor, angular: torch.Tensor) -> torch.Tensor:
    """``target - pos``, wrapped on the angular dimensions."""
    err = target - pos
    return torch.where(angular, wrap_to_pi(err), err)


def spring_force(
    pos: torch.Tensor,
    setpoint: torch.Tensor,
    vel_target: torch.Tensor,
    follow: torch.Tensor,
    kp: torch.Tensor,
    kd: torch.Tensor,
    angular: torch.Tensor,
) -> torch.Tensor:
    """Virtual spring force: towards ``setpoint``, or ``Kd * vel_target`` where ``follow``."""
    return torch.where(follow, kd * vel_target, kp * position_error(setpoint, pos, angular))


def log_saturate(force: torch.Tensor, limit: float, dim: int = -1) -> torch.Tensor:
    """Soft force saturation ``f * (a/|f|) * log(1 + |f|/a)`` (the authors' 120 N option)."""
    norm = torch.linalg.vector_norm(force, dim=dim, keepdim=True).clamp_min(1e-9)
    return force * (limit / norm) * torch.log1p(norm / limit)


def reference_step(
    pos: torch.Tensor,
    vel: torch.Tensor,
    setpoint: torch.Tensor,
    vel_target: torch.Tensor,
    follow: torch.Tensor,
    kp: torch.Tensor,
    kd: torch.Tensor,
    mass: torch.Tensor,
    f_ext: torch.Tensor,
    dt: float,
    angular: torch.Tensor,
    max_speed: float | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """One semi-implicit Euler step of the reference; returns ``(pos, vel, acc)``.

    ``max_speed`` (optional) clamps the speed of the non-angular dimensions together
    (the authors' |v| <= 2.4 m/s).
    """
    acc = (spring_force(pos, setpoint, vel_target, follow, kp, kd, angular) - kd * vel + f_ext) / mass
    vel = vel + acc * dt
    if max_speed is not None:
        linear = ~angular
        speed = torch.linalg.vector_norm(torch.where(linear, vel, 0.0), dim=-1, keepdim=True)
        scale = torch.clamp(max_speed / speed.clamp_min(1e-9), max=1.0)
        vel = torch.where(linear, vel * scale, vel)
    pos = pos + vel * dt
    pos = torch.where(angular, wrap_to_pi(pos), pos)
    return pos, vel, acc
