"""The ``facet-trl`` command line.

    facet-trl sim --num-envs 1024 --steps 200 --policy random   # step the batched env, report speed

Sub-commands are added as the library grows (training, evaluation, viewer, export).
"""

from __future__ import annotations

import argparse
import logging
import sys
import time

import torch
from tqdm import tqdm

from facet_trl.config import ConfigError
from facet_trl.envs.model_builder import ModelLoadError

log = logging.getLogger("facet_trl")


def _sim(args: argparse.Namespace) -> int:
    from facet_trl.envs import LeggedEnv

    if args.steps < 1:
        raise ConfigError(f"--steps must be >= 1, got {args.steps}")
    env = LeggedEnv(num_envs=args.num_envs, num_threads=args.threads, contact=args.contact, robot=args.robot,
                    randomization={"enabled": args.randomize})
    env.set_seed(args.seed)
    gen = torch.Generator().manual_seed(args.seed)
    td = env.reset()
    episodes_ended = 0
    start = time.perf_counter()
    for _ in tqdm(range(args.steps), desc=f"{args.robot} x{args.num_envs}", unit="step"):
        if args.policy == "random":
            td["action"] = torch.randn(args.num_envs, env.robot.num_joints, generator=gen)
        else:
            td["action"] = torch.zeros(args.num_envs, env.robot.num_joints)
        out, td = env.step_and_maybe_reset(td)
        episodes_ended += int(out["next", "done"].sum())
    elapsed = time.perf_counter() - start
    heights = out["next", "base_height"]
    log.info(
        "%d env steps in %.1f s: %.0f env steps/s (%.0f physics steps/s); %d episodes ended, %d diverged worlds reset; "
        "final base height mean %.3f m",
        args.num_envs * args.steps, elapsed, args.num_envs * args.steps / elapsed,
        args.num_envs * args.steps * env.core.substeps / elapsed, episodes_ended, env.divergence_count, heights.mean(),
    )
    env.close()
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="facet-trl", description="FACET force-adaptive legged control with TorchRL")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("sim", help="step the batched MuJoCo env with a zero or random policy and report its speed")
    sim.add_argument("--robot", default="go2")
    sim.add_argument("--num-envs", type=int, default=1024)
    sim.add_argument("--steps", type=int, default=200)
    sim.add_argument("--threads", type=int, default=2)
    sim.add_argument("--contact", default="pgs", help="contact preset: pgs, mjx or menagerie")
    sim.add_argument("--policy", choices=["zero", "random"], default="random")
    sim.add_argument("--randomize", action="store_true", help="turn on domain randomisation")
    sim.add_argument("--seed", type=int, default=0)
    sim.set_defaults(func=_sim)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.func(args)
    except (ConfigError, ModelLoadError) as err:
        log.error("%s", err)
        return 2


if __name__ == "__main__":
    sys.exit(main())
