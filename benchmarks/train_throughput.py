"""End-to-end training frames/s against env-only frames/s, measured in one run.

It builds a recipe's trainer (default ``facet_teacher``: Go2, N = 1024, T = 32) and
alternates, ``--reps`` times, one env-only batch (a second copy of the training env
stepped with random actions through ``step_and_maybe_reset``, ``N x T`` frames, no
networks) with
one training iteration (collection with the policy + PPO update + estimator update +
normaliser update). Alternating puts both under the same machine conditions. The ratio
is total env-only time over total training time (frames alike).

    python benchmarks/train_throughput.py                       # the README's figure
    python benchmarks/train_throughput.py train.fp32_matmul=bf16 ppo.bf16=true train.compile=true \
        estimator_training.every=2                              # with every speed option
    python benchmarks/train_throughput.py --recipe quickstart --reps 3 ppo.bf16=true
"""

from __future__ import annotations

import argparse
import logging
import statistics
import tempfile
import time

import torch

from facet_trl.training import Trainer, load_recipe
from facet_trl.training.collection import TrainingEnvFactory


def env_only_batch(env, td, steps: int, gen: torch.Generator):
    """Step ``env`` ``steps`` times with random actions; returns (seconds, next input)."""
    start = time.perf_counter()
    for _ in range(steps):
        td["action"] = torch.randn(env.action_spec.shape, generator=gen)
        _, td = env.step_and_maybe_reset(td)
    return time.perf_counter() - start, td


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--recipe", default="facet_teacher")
    parser.add_argument("--reps", type=int, default=6, help="even: estimator_training.every=2 alternates")
    parser.add_argument("overrides", nargs="*", help="recipe overrides, e.g. env.env.num_envs=512")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    with tempfile.TemporaryDirectory() as out:
        recipe = load_recipe(args.recipe, [*args.overrides, f"train.out_dir={out}", "evaluation.steps=0",
                                           f"train.iterations={args.reps + 3}"])
        trainer = Trainer(recipe, f"{out}/bench")
        frames = trainer.frames_per_batch
        steps = recipe.ppo.steps_per_env
        gen = torch.Generator().manual_seed(0)
        env = TrainingEnvFactory(recipe, recipe.env.env.num_envs)()
        env_td = env.reset()
        for _ in range(2):  # warm-up: first-call allocations, compilation, both phases of estimator_training.every=2
            trainer.step()
        env_s, collect, update = [], [], []
        for _ in range(args.reps):
            seconds, env_td = env_only_batch(env, env_td, steps, gen)
            env_s.append(seconds)
            row = trainer.step()
            collect.append(row["collect_s"])
            update.append(row["update_s"])
        trainer.close()
        env.close()
    train_s = [c + u for c, u in zip(collect, update)]
    ratios = [e / t for e, t in zip(env_s, train_s)]
    n = frames * args.reps
    print(f"recipe {args.recipe} {' '.join(args.overrides)}: {frames} frames per iteration, {args.reps} reps, "
          f"{torch.get_num_threads()} torch threads")
    print(f"env only      : {n / sum(env_s):8.0f} frames/s ({args.reps} batches)")
    print(f"training      : {n / sum(train_s):8.0f} frames/s ({args.reps} iterations); collection "
          f"{statistics.mean(collect):.2f} s + update {statistics.mean(update):.2f} s per iteration (means)")
    # rates are aggregated as total frames over total time: a median of per-iteration ratios is biased
    # when iterations differ in kind (estimator_training.every=2 alternates cheap and full updates)
    print(f"ratio         : {sum(env_s) / sum(train_s):.2f} (total env-only time / total training time; per "
          f"iteration: {', '.join(f'{r:.2f}' for r in ratios)}; median {statistics.median(ratios):.2f})")


if __name__ == "__main__":
    main()
