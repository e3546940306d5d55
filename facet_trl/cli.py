"""The ``facet-trl`` command line.

    facet-trl sim --num-envs 1024 --steps 200 --policy random   # step the batched env, report speed
    facet-trl train quickstart [key=value ...]                 # train a recipe (recipes/*.yaml or a path)
    facet-trl train --resume runs/quickstart [key=value ...]   # continue a run from its latest checkpoint
    facet-trl train --resume runs/quickstart --checkpoint ITER.pt --branch runs/b100   # a new run from a kept checkpoint
    facet-trl eval impulse --policy runs/quickstart/checkpoints/final.pt --policy ../shared/reference_policies/facet_go2.onnx
    facet-trl export runs/quickstart/checkpoints/final.pt                  # ONNX + TorchScript + JSON
    facet-trl finetune facet_student_wall student=STUDENT.pt   # its estimator on recorded walls (recipes/finetune/)
    facet-trl average avg.pt runs/R/checkpoints/iter_000020.pt runs/R/checkpoints/iter_000030.pt   # mean weights
    facet-trl play --policy runs/quickstart/checkpoints/final.pt [--record out.gif]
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
from facet_trl.training.checkpoint import CheckpointError
from facet_trl.training.trainer import TrainingStopped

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


def _train(args: argparse.Namespace) -> int:
    import pathlib

    import yaml

    from facet_trl.config import from_dict
    from facet_trl.training.config import Recipe
    from facet_trl.training.recipes import apply_overrides, load_recipe
    from facet_trl.training.trainer import Trainer, branch_run

    if (args.checkpoint or args.branch) and not args.resume:
        raise ConfigError("--checkpoint and --branch continue a run: give it with --resume RUN_DIR")
    if args.resume:
        run_dir = pathlib.Path(args.resume)
        config = run_dir / "config.yaml"
        if not config.is_file():
            raise ConfigError(f"--resume {run_dir}: no config.yaml there (not a run directory)")
        overrides = ([args.recipe] if args.recipe else []) + args.overrides
        recipe = from_dict(Recipe, apply_overrides(yaml.safe_load(config.read_text()), overrides))
        checkpoint = pathlib.Path(args.checkpoint) if args.checkpoint else run_dir / "checkpoints" / "latest.pt"
        if not checkpoint.is_file():
            raise ConfigError(f"no checkpoint {checkpoint} to resume from")
        if args.branch:
            run_dir = branch_run(run_dir, args.branch)
    else:
        if not args.recipe:
            raise ConfigError("name a recipe (e.g. facet-trl train quickstart) or --resume RUN_DIR")
        recipe = load_recipe(args.recipe, args.overrides)
        run_dir = pathlib.Path(recipe.train.out_dir) / (recipe.train.name or pathlib.Path(args.recipe).stem)
        if (run_dir / "checkpoints" / "latest.pt").is_file() and not args.overwrite:
            raise ConfigError(f"{run_dir} already holds a run: continue it with --resume {run_dir}, or pass --overwrite")
    trainer = Trainer(recipe, run_dir, resume=bool(args.resume), resume_from=checkpoint if args.resume else None)
    try:
        log.info("training %s (%s) in %s: %d iterations of %d frames", run_dir.name, recipe.stage, run_dir,
                 recipe.train.iterations, trainer.frames_per_batch)
        path = trainer.train()
        log.info("checkpoint %s; metrics %s", path, run_dir / "metrics.csv")
        if trainer.iteration >= recipe.train.iterations:
            result = trainer.evaluate()
            if result is not None:
                log.info("check (deterministic, %s): stand: survival %.0f %%, reward %.2f; walk at %.1f m/s: forward "
                         "%.2f m/s, survival %.0f %%, reward %.2f", run_dir / "eval.json", 100 * result["stand/survival"],
                         result["stand/reward"], result["walk/command_velocity"], result["walk/forward_velocity"],
                         100 * result["walk/survival"], result["walk/reward"])
    finally:
        trainer.close()
    return 0


EXPERIMENTS = ("walk", "impulse", "wall", "ablation", "compliance", "pull", "impedance-id")


def _eval(args: argparse.Namespace) -> int:
    import pathlib

    from facet_trl.config import from_dict
    from facet_trl.eval import policy_by_name
    from facet_trl.eval.ablation import AblationConfig, ablation_experiment
    from facet_trl.eval.compliance import ComplianceConfig, PullConfig, compliance_experiment, pull_experiment
    from facet_trl.eval.impedance_id import ImpedanceIdConfig, impedance_id_experiment
    from facet_trl.eval.impulse import ImpulseConfig, impulse_experiment
    from facet_trl.eval.walk import WalkConfig, walk_experiment
    from facet_trl.eval.wall import WallConfig, wall_experiment
    from facet_trl.training.recipes import apply_overrides

    experiments = {
        "walk": (WalkConfig, walk_experiment),
        "impulse": (ImpulseConfig, impulse_experiment), "wall": (WallConfig, wall_experiment),
        "ablation": (AblationConfig, lambda p, c, o: ablation_experiment(p, c, o, args.reference)),
        "compliance": (ComplianceConfig, compliance_experiment), "pull": (PullConfig, pull_experiment),
        "impedance-id": (ImpedanceIdConfig, impedance_id_experiment),
    }
    if args.num_envs < 1:
        raise ConfigError(f"--num-envs must be >= 1, got {args.num_envs}")
    config_cls, run = experiments[args.experiment]
    settings = apply_overrides({"num_envs": args.num_envs, "seed": args.seed}, args.set or [])
    cfg = from_dict(config_cls, settings, prefix=f"{args.experiment}.")
    policies = [policy_by_name(spec) for spec in args.policy]
    labels = [p.name for p in policies]
    if len(set(labels)) < len(labels):
        twice = sorted({n for n in labels if labels.count(n) > 1})
        raise ConfigError(f"two --policy entries are labelled {twice}: name them with LABEL=PATH")
    if args.experiment in ("compliance", "pull", "impedance-id") and not any(p.task == "facet" for p in policies):
        raise ConfigError(f"{args.experiment} needs a FACET policy (impedance commands); got only velocity policies")
    out = pathlib.Path(args.out) / args.experiment
    table = run(policies, cfg, out)
    log.info("%s: %d policies, %d envs -> %s\n%s", args.experiment, len(policies), cfg.num_envs, out,
             table.to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    return 0


def _export(args: argparse.Namespace) -> int:
    from facet_trl.export import export_checkpoint, onnx_parity

    files = export_checkpoint(args.checkpoint, args.out, args.name, torchscript=not args.no_torchscript)
    diff = onnx_parity(files["checkpoint"], files["onnx"])
    log.info("exported %s; onnxruntime vs torch: max |diff| %.2e over 50 steps", ", ".join(map(str, files.values())), diff)
    if diff > 1e-5:
        log.error("the ONNX graph does not match the policy (max |diff| %.2e > 1e-5)", diff)
        return 3
    return 0


def _finetune(args: argparse.Namespace) -> int:
    from facet_trl.training.scenario_finetune import load_finetune_config, run_scenario_finetune

    cfg = load_finetune_config(args.config, args.overrides)
    out = run_scenario_finetune(cfg)
    log.info("%s: %s with its estimator fine-tuned on recorded scenarios; losses %s", out, cfg.student, out.with_suffix(".csv"))
    return 0


def _average(args: argparse.Namespace) -> int:
    from facet_trl.training.checkpoint import save_checkpoint
    from facet_trl.training.checkpoint_average import average_checkpoints

    state = average_checkpoints(args.checkpoints)
    path = save_checkpoint(args.out, state)
    log.info("%s: the mean weights of %d checkpoints (iterations %s; normalisers of the last)", path,
             len(args.checkpoints), ", ".join(str(a["iteration"]) for a in state["averaged_from"]))
    return 0


def _play(args: argparse.Namespace) -> int:
    import pathlib

    from facet_trl.eval import policy_by_name
    from facet_trl.play import PlaySession, interactive, record

    session = PlaySession(policy_by_name(args.policy), seed=args.seed)
    try:
        if args.record:
            frames = record(session, pathlib.Path(args.record), seconds=args.seconds)
            log.info("recorded %d frames of %s to %s", frames, session.policy.name, args.record)
        else:
            interactive(session)
    finally:
        session.close()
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

    train = sub.add_parser("train", help="train a recipe (writes runs/NAME: config, metrics.csv, curves.png, checkpoints)")
    train.add_argument("recipe", nargs="?", help="recipe name (recipes/NAME.yaml) or YAML path")
    train.add_argument("overrides", nargs="*", help="dotted key=value overrides, e.g. train.iterations=10")
    train.add_argument("--resume", metavar="RUN_DIR", help="continue the run in RUN_DIR from its latest checkpoint")
    train.add_argument("--checkpoint", metavar="FILE",
                       help="with --resume: continue from FILE (e.g. RUN_DIR/checkpoints/iter_000150.pt) instead")
    train.add_argument("--branch", metavar="NEW_DIR",
                       help="with --resume: continue in the new run folder NEW_DIR and leave RUN_DIR as it is")
    train.add_argument("--overwrite", action="store_true", help="start afresh in an existing run directory")
    train.set_defaults(func=_train)

    ev = sub.add_parser("eval", help="run one of the paper's experiments on policies (writes CSV + PNG)")
    ev.add_argument("experiment", choices=EXPERIMENTS)
    ev.add_argument("--policy", action="append", required=True,
                    help="checkpoint .pt or reference NAME_go2.onnx, optionally LABEL=PATH; repeat to compare")
    ev.add_argument("--num-envs", type=int, default=64)
    ev.add_argument("--seed", type=int, default=0)
    ev.add_argument("--out", default="results", help="results folder (a sub-folder per experiment)")
    ev.add_argument("--reference", help="ablation: the policy label the table is normalised to (default: the first)")
    ev.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="experiment setting, e.g. --set duration=0.4 --set peaks=[100,200] (impulse); validated")
    ev.set_defaults(func=_eval)

    ex = sub.add_parser("export", help="export a checkpoint to ONNX + TorchScript + JSON and a policy checkpoint (checked with onnxruntime)")
    ex.add_argument("checkpoint")
    ex.add_argument("--out", help="folder (default: next to the checkpoint)")
    ex.add_argument("--name", help="file stem of the exported files (default: the checkpoint's)")
    ex.add_argument("--no-torchscript", action="store_true", help="write ONNX, JSON and the policy checkpoint only")
    ex.set_defaults(func=_export)

    ft = sub.add_parser("finetune", help="fine-tune a student's estimator on recorded scenarios (walls), distilled elsewhere")
    ft.add_argument("config", help="config name (recipes/finetune/NAME.yaml) or YAML path")
    ft.add_argument("overrides", nargs="*", help="dotted key=value overrides, e.g. epochs=5 walls.per_seed=4")
    ft.set_defaults(func=_finetune)

    avg = sub.add_parser("average", help="write a policy checkpoint holding the mean weights of checkpoints of one run")
    avg.add_argument("out", help="the policy checkpoint to write (.pt)")
    avg.add_argument("checkpoints", nargs="+", help="two or more checkpoints of the same model and stage")
    avg.set_defaults(func=_average)

    play = sub.add_parser("play", help="run a policy in MuJoCo's viewer (keys steer it, mouse drags push it)")
    play.add_argument("--policy", required=True, help="checkpoint .pt or reference NAME_go2.onnx")
    play.add_argument("--record", metavar="OUT.gif|OUT.mp4", help="render the scripted scene offscreen instead")
    play.add_argument("--seconds", type=float, default=6.0, help="length of the recorded scene")
    play.add_argument("--seed", type=int, default=0)
    play.set_defaults(func=_play)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.func(args)
    except (ConfigError, ModelLoadError, CheckpointError) as err:
        log.error("%s", err)
        return 2
    except TrainingStopped as err:
        log.error("%s", err)
        return 3


if __name__ == "__main__":
    sys.exit(main())
