"""External-force profiles as pure batched functions (forces in newtons, times in seconds)."""

from __future__ import annotations

import torch


def triangle_integral(t: torch.Tensor, duration: torch.Tensor) -> torch.Tensor:
    """Integral over [0, t] of a unit-peak triangle of base ``duration`` (peak at half time)."""
    half = 0.5 * duration
    t = t.clamp(torch.zeros_like(t), duration)
    rising = t * t / duration
    falling = 0.25 * duration + 2.0 * (t - half) - (t * t - half * half) / duration
    return torch.where(t <= half, rising, falling)


def triangle_step_average(elapsed: torch.Tensor, dt: float, duration: torch.Tensor) -> torch.Tensor:
    """Mean over the step [elapsed, elapsed + dt] of the unit-peak triangle, so that the
    applied impulse sums exactly to ``peak * duration / 2``."""
    return (triangle_integral(elapsed + dt, duration) - triangle_integral(elapsed, duration)) / dt


def spring_pull(
    anchor: torch.Tensor, pos: torch.Tensor, vel: torch.Tensor, kp: torch.Tensor, kd: torch.Tensor, max_force: float
) -> torch.Tensor:
    """A stiff tether ``kp (anchor - pos) - kd vel``, its norm clipped to ``max_force``."""
    force = kp * (anchor - pos) - kd * vel
    norm = torch.linalg.vector_norm(force, dim=-1, keepdim=True).clamp_min(1e-9)
    return force * torch.clamp(max_force / norm, max=1.0)
