"""``train.fp32_matmul``: reduced-precision fp32 matrix products, scoped and validated."""

import pytest
import torch

from facet_trl.config import ConfigError
from facet_trl.training.precision import fp32_matmul

CPU = torch.device("cpu")


def test_bf16_matmul_is_close_to_fp32_and_scoped():
    gen = torch.Generator().manual_seed(0)
    a, b = torch.randn(256, 512, generator=gen), torch.randn(512, 128, generator=gen)
    exact = (a.double() @ b.double()).float()
    before = torch.backends.mkldnn.matmul.fp32_precision
    with fp32_matmul("bf16", CPU):
        assert torch.backends.mkldnn.matmul.fp32_precision == "bf16"
        reduced = a @ b
    assert torch.backends.mkldnn.matmul.fp32_precision == before
    assert reduced.dtype == torch.float32
    # bf16 inputs (8-bit mantissa), fp32 accumulation: relative error ~ 2^-9 (exactly 0 on a CPU without bf16 support)
    assert float((reduced - exact).norm() / exact.norm()) < 1e-2
    assert float(((a @ b) - exact).norm() / exact.norm()) < 1e-5


def test_a_mode_of_another_device_is_refused_by_name():
    with pytest.raises(ConfigError, match=r"tf32.*cpu"), fp32_matmul("tf32", CPU):
        pass


def test_recipe_refuses_a_cuda_mode_on_cpu_and_a_bad_device():
    from facet_trl.training import load_recipe

    with pytest.raises(ConfigError, match="fp32_matmul='tf32'"):
        load_recipe("quickstart", ["train.fp32_matmul=tf32"])
    with pytest.raises(ConfigError, match=r"train\.device"):
        load_recipe("quickstart", ["train.device=gpu0"])
