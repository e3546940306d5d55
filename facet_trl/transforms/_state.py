"""Helpers for transforms that keep per-env state in the tensordict (masked partial resets)."""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey


def reset_mask(tensordict: TensorDictBase | None, batch: torch.Size, device: torch.device) -> torch.Tensor:
    """The envs being reset, ``[*batch]`` bool: the ``_reset`` entry, or every env when absent."""
    mask = tensordict.get("_reset", None) if tensordict is not None else None
    if mask is None:
        return torch.ones(batch, dtype=torch.bool, device=device)
    return mask.reshape(batch)


def expand_mask(mask: torch.Tensor, value: torch.Tensor) -> torch.Tensor:
    """``mask`` [*batch] viewed with trailing singleton dims to broadcast against ``value``."""
    return mask.reshape(*mask.shape, *([1] * (value.dim() - mask.dim())))


def reset_ids(tensordict: TensorDictBase | None, batch: torch.Size, device: torch.device) -> torch.Tensor:
    """Indices of the envs being reset (all when there is no ``_reset`` entry)."""
    return reset_mask(tensordict, batch, device).nonzero().squeeze(-1)


def scatter_state(
    tensordict: TensorDictBase | None, tensordict_reset: TensorDictBase, key: NestedKey, ids: torch.Tensor,
    fresh: torch.Tensor,
) -> None:
    """Write ``fresh`` (one row per id) into the rows ``ids`` of ``key``, keeping the other rows
    of ``tensordict`` (zeros where it has none)."""
    old = tensordict.get(key, None) if tensordict is not None else None
    batch = tensordict_reset.batch_size
    if old is None or old.shape[: len(batch)] != batch:
        old = torch.zeros((*batch, *fresh.shape[1:]), dtype=fresh.dtype, device=fresh.device)
    tensordict_reset.set(key, old.index_put((ids,), fresh.to(old.dtype)))


def reset_rows(tensordict_reset: TensorDictBase, keys, ids: torch.Tensor) -> TensorDictBase:
    """A small tensordict of ``keys`` holding only the rows ``ids`` (the envs being reset)."""
    return TensorDict({k: tensordict_reset.get(k)[ids] for k in keys}, batch_size=[len(ids)], device=tensordict_reset.device)
