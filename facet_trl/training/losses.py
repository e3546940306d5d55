"""Small batched losses shared by the PPO update and the estimator's regression."""

from __future__ import annotations

import torch


def masked_mse(pred: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Mean over the valid rows ``valid`` [..., 1] of the squared error averaged over features."""
    weight = valid.to(pred.dtype)
    return ((pred - target).square().mean(-1, keepdim=True) * weight).sum() / weight.sum().clamp_min(1.0)
