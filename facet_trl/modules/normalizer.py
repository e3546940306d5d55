"""``EmpiricalNormalizer``: running mean/variance normalisation that lives inside a network.

Being a module with buffers, the statistics travel with the network's ``state_dict``
and into exports. Statistics change only through an explicit :meth:`update` (the
trainer calls it on each collected batch), never as a side effect of ``forward``:
observations normalised at collection time must not be renormalised differently when
the same batch is replayed for the PPO update. :meth:`freeze` stops updates for good
(stage 2 of FACET).
"""

from __future__ import annotations

import torch
from torch import nn


class EmpiricalNormalizer(nn.Module):
    """Normalises the last dimension by running statistics: ``clip((x - mean) / sqrt(var + eps))``.

    Args:
        dim: size of the last dimension.
        eps: variance floor.
        clip: bound of the normalised values (None: no clipping).
    """

    def __init__(self, dim: int, eps: float = 1e-5, clip: float | None = 10.0):
        super().__init__()
        self.eps, self.clip = eps, clip
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("var", torch.ones(dim))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        self.register_buffer("frozen", torch.zeros((), dtype=torch.bool))

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Fold the samples ``x`` [..., dim] into the statistics (Chan et al.'s parallel update)."""
        if bool(self.frozen):
            return
        x = x.reshape(-1, x.shape[-1]).to(self.mean.dtype)
        n = x.shape[0]
        if n == 0:
            return
        batch_mean = x.mean(0)
        batch_var = x.var(0, unbiased=False)
        total = self.count + n
        delta = batch_mean - self.mean
        w_old, w_new = (self.count / total).to(self.mean.dtype), torch.tensor(n / float(total), dtype=self.mean.dtype)
        self.mean.add_(delta * w_new)
        self.var.copy_(w_old * self.var + w_new * batch_var + w_old * w_new * delta.square())
        self.count.copy_(total)

    def freeze(self, frozen: bool = True) -> None:
        self.frozen.fill_(frozen)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = (x - self.mean) / torch.sqrt(self.var + self.eps)
        return out if self.clip is None else out.clamp(-self.clip, self.clip)
