"""The estimator GRU's truncated BPTT: SequenceGRUModule against TorchRL's GRUModule, measured in one run.

One forward and backward over ``[envs, T]`` sequences (the teacher's estimator minibatch: 512 envs x 32
steps; input 128, hidden 256) that restart where ``is_init`` is set (``--resets`` of the steps, the share
in a Go2 teacher batch is about 4 %). The two alternate ``--reps`` times so both see the same machine
conditions; the ratio is TorchRL's total time over ours.

    python benchmarks/estimator_bptt.py
    python benchmarks/estimator_bptt.py --envs 256 --fp32-matmul bf16   # a student minibatch, bf16 products
"""

from __future__ import annotations

import argparse
import time

import torch
from tensordict import TensorDict
from torchrl.modules import GRUModule, set_recurrent_mode

from facet_trl.modules import SequenceGRUModule
from facet_trl.training.precision import fp32_matmul

KEYS = {"in_keys": ["x", "hx", "is_init"], "out_keys": ["out", ("next", "hx")]}


def fwd_bwd(module, data: TensorDict, weight: torch.Tensor) -> float:
    start = time.perf_counter()
    module.zero_grad()
    with set_recurrent_mode(True):
        out = module(data.clone(False))["out"]
    (out * weight).sum().backward()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", type=int, default=512)
    parser.add_argument("--steps", type=int, default=32)
    parser.add_argument("--resets", type=float, default=0.04)
    parser.add_argument("--reps", type=int, default=10)
    parser.add_argument("--fp32-matmul", default="ieee", choices=["ieee", "bf16"])
    args = parser.parse_args()
    torch.manual_seed(0)
    sizes = {"input_size": 128, "hidden_size": 256}
    theirs = GRUModule(**sizes, **KEYS, recurrent_backend="scan", recurrent_recompute="full")
    ours = SequenceGRUModule(**sizes, **KEYS)
    ours.load_state_dict(theirs.state_dict())
    shape = (args.envs, args.steps)
    is_init = torch.rand(*shape, 1) < args.resets
    hx = torch.zeros(*shape, 1, 256)
    hx[:, 0] = torch.randn(args.envs, 1, 256)
    data = TensorDict({"x": torch.randn(*shape, 128), "hx": hx, "is_init": is_init}, list(shape))
    weight = torch.randn(*shape, 256)
    times: dict[str, list[float]] = {"torchrl": [], "ours": []}
    with fp32_matmul(args.fp32_matmul, torch.device("cpu")):
        for _ in range(2):  # warm-up
            fwd_bwd(theirs, data, weight), fwd_bwd(ours, data, weight)
        for _ in range(args.reps):
            times["torchrl"].append(fwd_bwd(theirs, data, weight))
            times["ours"].append(fwd_bwd(ours, data, weight))
    print(f"{args.envs} envs x {args.steps} steps, {is_init.float().mean():.1%} resets, fp32 products "
          f"{args.fp32_matmul}, {torch.get_num_threads()} threads, {args.reps} reps (forward + backward):")
    for name, values in times.items():
        print(f"  {name:8s} {1000 * sum(values) / len(values):7.1f} ms")
    print(f"  ratio    {sum(times['torchrl']) / sum(times['ours']):7.2f} (TorchRL's time / ours)")


if __name__ == "__main__":
    main()
