"""Small batched measurements on evaluation rollouts ``[N, T]`` (pure functions of the rollout)."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase


def failure_free(out: TensorDictBase, start: int = 0) -> torch.Tensor:
    """[N] True where the episode never ended and no non-foot body touched the ground from step ``start`` on."""
    nxt = out["next"]
    ended = nxt["terminated"].squeeze(-1).any(-1)
    return ~ended & ~nxt["undesired_contact"].any(-1)[:, start:].any(-1)


def bodies_touched(out: TensorDictBase, start: int = 0) -> torch.Tensor:
    """[B] fraction of the envs in which each watched body (the robot's ``contact_bodies``) touched the
    ground from step ``start`` on (what makes :func:`failure_free` fail, body by body)."""
    return out["next", "undesired_contact"][:, start:].any(1).float().mean(0)


def first_failure(out: TensorDictBase) -> torch.Tensor:
    """[N] index of the first failing step (T where none failed)."""
    nxt = out["next"]
    bad = nxt["undesired_contact"].any(-1) | nxt["terminated"].squeeze(-1)
    steps = bad.shape[1]
    return torch.where(bad.any(-1), bad.float().argmax(-1), torch.full_like(bad[:, 0], steps, dtype=torch.int64))


def first_episode(out: TensorDictBase) -> torch.Tensor:
    """[N, T] True up to and including each env's first ``done`` step (rollouts restart ended episodes)."""
    done = out["next", "done"].squeeze(-1)
    return (done.cumsum(-1) - done.long()) == 0


def survived(out: TensorDictBase) -> torch.Tensor:
    """[N] True where the episode never ended (terminations only; light body contacts allowed)."""
    return ~out["next", "terminated"].squeeze(-1).any(-1)


def impulse_integral(out: TensorDictBase, dt: float) -> torch.Tensor:
    """[N] ``∫|F| dt`` of the external force the env applied during each env's first episode."""
    mag = torch.linalg.vector_norm(out["next", "applied_ext_force"], dim=-1)
    return (mag * first_episode(out)).sum(-1) * dt


def heading_frame_xy(out: TensorDictBase) -> torch.Tensor:
    """[N, T, 2] base xy relative to its start, in the heading frame of the first step (forward, left)."""
    pos = out["next", "base_pos_w"][..., :2] - out["base_pos_w"][:, :1, :2]
    yaw = out["base_yaw"][:, :1, 0]
    c, s = torch.cos(yaw)[..., None], torch.sin(yaw)[..., None]
    return torch.stack([c[..., 0] * pos[..., 0] + s[..., 0] * pos[..., 1], -s[..., 0] * pos[..., 0] + c[..., 0] * pos[..., 1]], -1)


def commanded(out: TensorDictBase, dt: float, since: float = 1.0, until: float | None = None) -> torch.Tensor:
    """[N] mean forward speed (base frame x) between ``since`` and ``until`` seconds."""
    v = out["next", "base_lin_vel_b"][..., 0]
    a, b = int(since / dt), None if until is None else int(until / dt)
    return v[:, a:b].mean(-1)
