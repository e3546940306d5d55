"""The highest training-to-env ratio this CPU allows a recipe, from the PPO update's matrix products alone.

``train_throughput.py`` measures the ratio (env-only time over collection + update time). This
script bounds it from above: it times, on this CPU and at the recipe's minibatch size, the three
matrix products of every linear layer of the actor and critic (forward, and the two of the
backward pass), sums them over the PPO epochs and minibatches, and divides one env-only batch's
time by that batch's time plus this sum. The bound leaves out everything else an iteration does
(the policy during collection, the non-linearities, the estimator's BPTT, the optimiser), so the
measured ratio is below it; a bound under a target says the target needs faster matrix products
(bf16 hardware with ``train.fp32_matmul=bf16 ppo.bf16=true``, a GPU) or less PPO work.

    python benchmarks/update_ceiling.py                       # facet_teacher, the README's figure
    python benchmarks/update_ceiling.py --recipe vanilla
"""

from __future__ import annotations

import argparse
import logging
import tempfile
import time

import torch
from torch import nn

from facet_trl.training import Trainer, load_recipe
from facet_trl.training.collection import TrainingEnvFactory


def seconds(a: torch.Tensor, b: torch.Tensor, reps: int = 5) -> float:
    """The median time of ``a @ b`` over ``reps`` runs, after one warm-up."""
    a @ b
    times = []
    for _ in range(reps):
        start = time.perf_counter()
        a @ b
        times.append(time.perf_counter() - start)
    return sorted(times)[len(times) // 2]


def layer_seconds(layer: nn.Linear, rows: int) -> float:
    """Forward ``X W^T``, and the backward's ``dY W`` and ``dY^T X``, for ``rows`` inputs."""
    x, w = torch.randn(rows, layer.in_features), torch.randn(layer.out_features, layer.in_features)
    dy = torch.randn(rows, layer.out_features)
    return seconds(x, w.t()) + seconds(dy, w) + seconds(dy.t(), x)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--recipe", default="facet_teacher")
    parser.add_argument("overrides", nargs="*", help="recipe overrides, e.g. env.env.num_envs=512")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    with tempfile.TemporaryDirectory() as out:
        recipe = load_recipe(args.recipe, [*args.overrides, f"train.out_dir={out}", "evaluation.steps=0"])
        trainer = Trainer(recipe, f"{out}/bench")
        ppo, frames, steps = recipe.ppo, trainer.frames_per_batch, recipe.ppo.steps_per_env
        layers = [m for net in (trainer.ppo.loss.actor_network, trainer.ppo.loss.critic_network)
                  for m in net.modules() if isinstance(m, nn.Linear)]
        rows = frames // ppo.minibatches
        updates = ppo.epochs * ppo.minibatches
        matmul_s = updates * sum(layer_seconds(layer, rows) for layer in layers)
        flops = updates * 6 * rows * sum(layer.in_features * layer.out_features for layer in layers)
        env = TrainingEnvFactory(recipe, recipe.env.env.num_envs)()
        td, gen = env.reset(), torch.Generator().manual_seed(0)
        env_s = []
        for _ in range(2):  # the second batch is timed: the first pays for first-call allocations
            start = time.perf_counter()
            for _ in range(steps):
                td["action"] = torch.randn(env.action_spec.shape, generator=gen)
                _, td = env.step_and_maybe_reset(td)
            env_s.append(time.perf_counter() - start)
        env.close()
        trainer.close()
    print(f"recipe {args.recipe} {' '.join(args.overrides)}: {frames} frames per iteration, "
          f"{torch.get_num_threads()} torch threads")
    print(f"PPO update    : {len(layers)} linear layers, {updates} minibatches of {rows}: {flops / 1e9:.0f} GFLOP of "
          f"matrix products, {matmul_s:.2f} s on this CPU ({flops / matmul_s / 1e9:.0f} GFLOP/s)")
    print(f"env only      : {env_s[-1]:.2f} s per batch ({frames / env_s[-1]:.0f} frames/s)")
    print(f"ratio ceiling : {env_s[-1] / (env_s[-1] + matmul_s):.2f} (env-only time / (env-only time + the PPO "
          f"update's matrix products))")


if __name__ == "__main__":
    main()
