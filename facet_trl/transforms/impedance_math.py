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

import math

import torch

from facet_trl.math import wrap_to_pi


def critical_damping(kp: torch.Tensor, ratio: float) -> torch.Tensor:
    """``Kd = ratio * sqrt(Kp)`` (paper: 2.0, the authors' code: 1.8)."""
    return ratio * torch.sqrt(kp.clamp_min(0.0))


def position_error(target: torch.Tensor, pos: torch.Tensor, angular: torch.Tensor) -> torch.Tensor:
    """``target - pos``, wrapped to [-pi, pi] on the angular dimensions."""
    err = target - pos
    return err - (2.0 * math.pi) * angular * torch.round(err / (2.0 * math.pi))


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


def reference_advance(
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
    substeps: int,
    angular: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """``substeps`` semi-implicit Euler steps of length ``dt / substeps`` as one linear map.

    With the command and force held over the step, each substep is affine in the error
    ``e = x - x_des`` and the velocity: ``(e, v) <- S (e, v) + c``. The map ``S^n`` and its
    offset are computed on the command's (small) shape and applied to every lane at once,
    which gives exactly the substepped integration at the cost of a single step.
    Returns ``(pos, vel, acc)`` with ``acc`` the acceleration at the start; angular
    positions are not wrapped (they stay continuous along a lane).
    """
    h = dt / substeps
    alpha = torch.where(follow, 0.0, kp / mass)
    beta = kd / mass
    u = (torch.where(follow, kd * vel_target, 0.0) + f_ext) / mass
    s00, s01, s10, s11 = 1.0 - h * h * alpha, h * (1.0 - h * beta), -h * alpha, 1.0 - h * beta
    # accumulate M = S^n and g = (S^(n-1) + ... + I) c with c = (h^2 u, h u)
    m00, m01, m10, m11 = torch.ones_like(s00), torch.zeros_like(s00), torch.zeros_like(s00), torch.ones_like(s00)
    g0, g1 = torch.zeros_like(u), torch.zeros_like(u)
    c0, c1 = h * h * u, h * u
    for _ in range(substeps):
        m00, m01, m10, m11 = s00 * m00 + s01 * m10, s00 * m01 + s01 * m11, s10 * m00 + s11 * m10, s10 * m01 + s11 * m11
        g0, g1 = s00 * g0 + s01 * g1 + c0, s10 * g0 + s11 * g1 + c1
    err = -position_error(setpoint, pos, angular)
    new_vel = m10 * err + m11 * vel + g1
    acc = -alpha * err - beta * vel + u
    # the position moves by the change of its error; angles are left unwrapped (every consumer wraps differences)
    new_pos = pos + ((m00 - 1.0) * err + m01 * vel + g0)
    return new_pos, new_vel, acc
