"""Reduced-precision fp32 matrix products for training iterations (TF32's counterpart on CPU: bf16).

``fp32_matmul("bf16")`` makes oneDNN compute fp32 matrix products with bf16 inputs and
fp32 accumulation (AMX / AVX512-BF16 on recent x86 CPUs); ``"tf32"`` does the same with
TF32 on CUDA. Tensors, parameters and every other op stay fp32, unlike autocast. The
trainer enters it around each iteration (collection and update).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import torch

from facet_trl.config import ConfigError

MODES = {"cpu": ("ieee", "bf16"), "cuda": ("ieee", "tf32")}


def _backend(device: torch.device):
    return torch.backends.mkldnn.matmul if device.type == "cpu" else torch.backends.cuda.matmul


def check_fp32_matmul(mode: str, device: torch.device) -> None:
    allowed = MODES.get(device.type, ("ieee",))
    if mode not in allowed:
        raise ConfigError(f"train.fp32_matmul={mode!r} is not available on {device.type} (choose from {list(allowed)})")


@contextlib.contextmanager
def fp32_matmul(mode: str, device: torch.device) -> Iterator[None]:
    """Within the block, fp32 matrix products on ``device`` use ``mode`` (``ieee``: full fp32)."""
    check_fp32_matmul(mode, device)
    backend = _backend(device)
    previous = backend.fp32_precision
    backend.fp32_precision = mode
    try:
        yield
    finally:
        backend.fp32_precision = previous
