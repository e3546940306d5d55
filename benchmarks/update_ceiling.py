"""The highest training-to-env ratio this CPU allows a recipe, from the matrix products of one iteration.

``train_throughput.py`` measures the ratio (env-only time over collection + update time). This
script bounds it from above: it profiles one training iteration (collection, PPO and estimator
updates, as the trainer runs them) and sums the time of its matrix products (``aten::mm``,
``addmm``, ``bmm``, ...; the networks' forward and backward passes and the GRU's steps), then
divides one env-only batch's time by that batch's time plus this sum. An iteration steps the
same env and runs these products, and does more (non-linearities, indexing, the optimiser), so
the measured ratio is below the bound; a bound under a target says the target needs faster
matrix products (bf16 hardware with ``train.fp32_matmul=bf16 ppo.bf16=true``, a GPU) or fewer of
them.

    python benchmarks/update_ceiling.py                       # facet_teacher, the README's figure
    python benchmarks/update_ceiling.py --recipe vanilla
"""

from __future__ import annotations

import argparse
import logging
import tempfile

import torch
from train_throughput import env_only_batch  # this folder's benchmark (the script's folder is on sys.path)

from facet_trl.training import Trainer, load_recipe
from facet_trl.training.collection import TrainingEnvFactory

MATMUL_OPS = {"aten::mm", "aten::addmm", "aten::bmm", "aten::baddbmm", "aten::mv", "aten::addmv",
              "aten::_addmm_activation"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--recipe", default="facet_teacher")
    parser.add_argument("overrides", nargs="*", help="recipe overrides, e.g. env.env.num_envs=512")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    with tempfile.TemporaryDirectory() as out:
        recipe = load_recipe(args.recipe, [*args.overrides, f"train.out_dir={out}", "evaluation.steps=0",
                                           "train.iterations=4"])
        trainer = Trainer(recipe, f"{out}/bench")
        frames, steps = trainer.frames_per_batch, recipe.ppo.steps_per_env
        for _ in range(2):  # warm-up: first-call allocations, compilation, both phases of estimator_training.every=2
            trainer.step()
        with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as prof:
            row = trainer.step()
        ops = {e.key: e.self_cpu_time_total / 1e6 for e in prof.key_averages() if e.key in MATMUL_OPS}
        trainer.close()
        env = TrainingEnvFactory(recipe, recipe.env.env.num_envs)()
        td, gen = env.reset(), torch.Generator().manual_seed(0)
        env_s = []
        for _ in range(2):  # the second batch is timed: the first pays for first-call allocations
            seconds, td = env_only_batch(env, td, steps, gen)
            env_s.append(seconds)
        env.close()
    matmul_s = sum(ops.values())
    print(f"recipe {args.recipe} {' '.join(args.overrides)}: {frames} frames per iteration, "
          f"{torch.get_num_threads()} torch threads")
    print(f"iteration     : collection {row['collect_s']:.2f} s + update {row['update_s']:.2f} s (profiled); matrix "
          f"products {matmul_s:.2f} s of it ({', '.join(f'{k[6:]} {v:.2f} s' for k, v in sorted(ops.items()))})")
    print(f"env only      : {env_s[-1]:.2f} s per batch ({frames / env_s[-1]:.0f} frames/s)")
    print(f"ratio ceiling : {env_s[-1] / (env_s[-1] + matmul_s):.2f} (env-only time / (env-only time + the "
          f"iteration's matrix products)); this iteration's ratio {env_s[-1] / (row['collect_s'] + row['update_s']):.2f}")


if __name__ == "__main__":
    main()
