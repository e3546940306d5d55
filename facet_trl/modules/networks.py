"""``ConcatMLP``: the MLP block of FACET's actor, critic and encoders.

It concatenates its inputs (asymmetric actors and critics read several tensordict
keys), normalises them with an :class:`EmpiricalNormalizer` it owns, and runs an MLP of
``Linear -> LayerNorm -> activation`` blocks (the authors' block: LayerNorm before Mish).
Inputs that other networks produce (a latent, an estimate) can be left out of the
normalisation: their statistics would drift as those networks learn.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import torch
from torch import nn
from torchrl.modules import MLP

from facet_trl.config import ConfigError
from facet_trl.modules.normalizer import EmpiricalNormalizer

ACTIVATIONS = {"mish": nn.Mish, "elu": nn.ELU, "relu": nn.ReLU, "tanh": nn.Tanh}


@dataclass
class NetworkConfig:
    """Hidden sizes, activation, LayerNorm in each block, input normalisation."""

    hidden: tuple[int, ...] = (256, 256, 256)
    activation: Literal["mish", "elu", "relu", "tanh"] = "mish"
    layer_norm: bool = True
    normalize_inputs: bool = True

    def __post_init__(self) -> None:
        if not self.hidden or min(self.hidden) < 1:
            raise ConfigError(f"network hidden sizes must be positive, got {self.hidden}")


class ConcatMLP(nn.Module):
    """``MLP(cat(normalise(normalised inputs), other inputs))``.

    Args:
        in_dims: sizes of the inputs, in the order they are passed.
        out_dim: output size.
        cfg: the network's shape.
        normalize: per input, whether the normaliser covers it (default: all of them).
    """

    def __init__(self, in_dims: Sequence[int], out_dim: int, cfg: NetworkConfig, normalize: Sequence[bool] | None = None):
        super().__init__()
        in_features = int(sum(in_dims))
        self.normalize = tuple(normalize) if normalize is not None else (True,) * len(in_dims)
        if len(self.normalize) != len(in_dims):
            raise ConfigError(f"normalize has {len(self.normalize)} flags for {len(in_dims)} inputs")
        normalized = sum(d for d, flag in zip(in_dims, self.normalize) if flag)
        self.normalizer = EmpiricalNormalizer(normalized) if cfg.normalize_inputs and normalized else None
        self.mlp = MLP(
            in_features=in_features,
            out_features=out_dim,
            num_cells=list(cfg.hidden),
            activation_class=ACTIVATIONS[cfg.activation],
            norm_class=nn.LayerNorm if cfg.layer_norm else None,
            norm_kwargs=[{"normalized_shape": h} for h in cfg.hidden] if cfg.layer_norm else None,
        )

    def inputs(self, *inputs: torch.Tensor) -> torch.Tensor:
        """The concatenated inputs the normaliser covers (what :meth:`EmpiricalNormalizer.update` takes)."""
        return torch.cat([x for x, flag in zip(inputs, self.normalize) if flag], -1)

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        if self.normalizer is None:
            return self.mlp(torch.cat(inputs, -1))
        normalized = self.normalizer(self.inputs(*inputs))
        others = [x for x, flag in zip(inputs, self.normalize) if not flag]
        return self.mlp(torch.cat([normalized, *others], -1))


def compile_networks(*modules: nn.Module) -> int:
    """``torch.compile`` every :class:`ConcatMLP` inside ``modules`` in place; returns how many.

    In place (``nn.Module.compile``) keeps parameter names, so checkpoints and exports
    are unchanged. Shapes are static: a run sees a few batch sizes (collection, the
    value pass, minibatches), each compiled once, with and without gradients and
    autocast; all instances share ``ConcatMLP.forward``'s cache, whose limit is raised
    to hold them.
    """
    nets = {id(m): m for module in modules for m in module.modules() if isinstance(m, ConcatMLP)}
    # torch's own knob for this (its recompile warning names it); there is no torch.compiler equivalent
    torch._dynamo.config.recompile_limit = max(torch._dynamo.config.recompile_limit, 16 * len(nets))
    for net in nets.values():
        net.compile(dynamic=False)
    return len(nets)
