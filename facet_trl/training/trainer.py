"""Run a recipe: collect, update, log, checkpoint, resume.

A run directory holds::

    config.yaml            the resolved recipe (what --resume reads)
    metrics.csv            one row per iteration
    curves.png             the curves of metrics.csv
    train.log              the log
    checkpoints/latest.pt  every ``train.checkpoint_every`` iterations and on Ctrl-C
    checkpoints/iter_NNNNNN.pt  the same, kept (``train.keep_checkpoints``)
    checkpoints/final.pt   at the end
    eval.json              the end-of-run check (``evaluation.steps > 0``)

A checkpoint holds the modules (normalisers inside), the optimisers, the iteration,
the random-number states (global and the transforms' generators), the simulation's
full state and the collector's carried tensordict (the next step's input, with every
transform's per-env state), so a resumed single-process run continues exactly as if
it had not stopped. Ctrl-C finishes the current iteration, saves and exits; a second
Ctrl-C stops at once (the last checkpoint stays).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import pathlib
import random
import shutil
import signal
import time
from typing import Any

import numpy as np
import torch
import yaml
from tensordict import TensorDictBase
from tensordict.nn import TensorDictSequential
from torch import nn
from tqdm import tqdm

from facet_trl.config import ConfigError, from_dict, to_dict
from facet_trl.modules import PolicySwitch, actor_mean, compile_networks, make_estimator
from facet_trl.training.agent import Agent, build_agent, student_agent
from facet_trl.training.checkpoint import CheckpointError, load_checkpoint, rng_state, save_checkpoint, set_rng_state
from facet_trl.training.collection import TrainingEnvFactory, make_collector
from facet_trl.training.config import Recipe
from facet_trl.training.estimator_training import (
    ActionMatching,
    EstimatorTrainer,
    LatentProbe,
    Target,
    explicit_target,
    latent_target,
)
from facet_trl.training.evaluate import evaluate_scenes
from facet_trl.training.ppo import PPO, NonFiniteLossError, normalized_nets, update_normalizers
from facet_trl.training.precision import fp32_matmul
from facet_trl.training.run_log import RunLog
from facet_trl.training.teacher_anchor import TeacherAnchor
from facet_trl.transforms.observation_groups import LAG_KEYS, REFERENCE_KEYS, reference_lag, reference_targets

log = logging.getLogger(__name__)

CHECKPOINT_FORMAT = 1


class TrainingStopped(RuntimeError):
    """Training stopped on an error it cannot recover from (the message says which checkpoint is the last good one)."""


def env_generators(env) -> dict[str, torch.Generator]:
    """The transforms' random generators by name (the base env's lives in its snapshot)."""
    out = {}
    for k, transform in enumerate(env.transform):
        gen = getattr(transform, "generator", None)
        if isinstance(gen, torch.Generator):
            out[f"{k}:{type(transform).__name__}"] = gen
    return out


def transform_counters(env) -> dict[str, int]:
    """Global progress counters of the transforms (the force curriculum's ``env_steps``)."""
    return {f"{k}:{type(t).__name__}": int(t.env_steps) for k, t in enumerate(env.transform) if hasattr(t, "env_steps")}


def set_transform_counters(env, counters: dict[str, int]) -> None:
    for k, t in enumerate(env.transform):
        name = f"{k}:{type(t).__name__}"
        if name in counters:
            t.env_steps = counters[name]


def load_agent_from(path: str | pathlib.Path, observation_spec, action_spec) -> tuple[Agent, Recipe, dict[str, Any]]:
    """The agent of checkpoint ``path`` (any stage), its recipe and the raw checkpoint."""
    ckpt = load_checkpoint(path)
    recipe = from_dict(Recipe, ckpt["recipe"])
    if recipe.stage == "student":
        agent = student_agent(build_agent("teacher", observation_spec, action_spec, recipe.model), action_spec)
        agent.teacher = None  # the teacher's weights are not in a student's checkpoint
    else:
        agent = build_agent(recipe.stage, observation_spec, action_spec, recipe.model)
    _load_modules(agent, ckpt, path)
    return agent, recipe, ckpt


def _load_modules(agent: Agent, ckpt: dict[str, Any], path, skip: tuple[str, ...] = ()) -> None:
    modules = {k: v for k, v in agent.modules().items() if k not in skip}
    stored = ckpt.get("modules", {})
    missing = sorted(set(modules) - set(stored))
    if missing:
        raise CheckpointError(f"checkpoint {str(path)!r} has no weights for {missing} (stage {ckpt.get('stage')!r})")
    for name, module in modules.items():
        try:
            module.load_state_dict(stored[name])
        except RuntimeError as err:
            raise CheckpointError(f"checkpoint {str(path)!r}: {name} does not fit this recipe's model: {err}") from err


def branch_run(source: str | pathlib.Path, into: str | pathlib.Path) -> pathlib.Path:
    """Start the run folder ``into`` as a branch of the run in ``source``: its ``config.yaml`` and
    ``metrics.csv`` (which the resume cuts at the checkpoint's iteration); ``source`` is not touched.
    Resume it with ``Trainer(recipe, into, resume=True, resume_from=CHECKPOINT)``."""
    source, into = pathlib.Path(source), pathlib.Path(into)
    if source.resolve() == into.resolve():
        raise ConfigError(f"cannot branch {source} into itself")
    if (into / "checkpoints").exists():  # a branch that failed before its first checkpoint can be retried
        raise ConfigError(f"{into} already holds a run: branch into a new folder")
    into.mkdir(parents=True, exist_ok=True)
    for name in ("config.yaml", "metrics.csv"):
        if (source / name).is_file():
            shutil.copyfile(source / name, into / name)
    return into


class Trainer:
    """Trains ``recipe`` in ``run_dir``: a fresh run, or with ``resume=True`` one that continues from
    ``resume_from`` (a checkpoint file; default ``run_dir/checkpoints/latest.pt``)."""

    def __init__(self, recipe: Recipe, run_dir: str | pathlib.Path, resume: bool = False,
                 resume_from: str | pathlib.Path | None = None):
        if resume_from is not None and not resume:
            raise ValueError("resume_from needs resume=True")
        self.recipe, self.run_dir = recipe, pathlib.Path(run_dir)
        self.ckpt_dir = self.run_dir / "checkpoints"
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self._log_handler = logging.FileHandler(self.run_dir / "train.log")
        self._log_handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        logging.getLogger("facet_trl").addHandler(self._log_handler)
        self.device = torch.device(recipe.train.device)
        if self.device.type == "cuda" and not torch.cuda.is_available():
            self._detach_log()
            raise ConfigError("train.device is cuda but torch sees no CUDA device (use train.device=cpu)")
        torch.set_num_threads(recipe.train.threads)
        random.seed(recipe.seed)
        np.random.seed(recipe.seed)
        torch.manual_seed(recipe.seed)

        num_envs = recipe.env.env.num_envs
        single = recipe.collector.kind == "single"
        self.env = TrainingEnvFactory(recipe, num_envs if single else 1)()
        spec, action_spec = self.env.observation_spec, self.env.action_spec
        self.fresh_estimator = False
        try:  # a refused checkpoint (missing, wrong stage or model) leaves no open env or log handler behind
            self.agent = self._build_agent(spec, action_spec, initialise=not resume).to(self.device)
        except BaseException:
            self.env.close()
            self._detach_log()
            raise
        if not single:
            self.env.close()
            self.env = None
        self.switch, policy = None, self.agent.policy
        if recipe.estimator_training.teacher_rollout_iterations > 0:  # the first batches come from the teacher
            self.switch = PolicySwitch(self.agent.teacher, self.agent.actor)
            policy = TensorDictSequential(self.agent.estimator, self.switch)
        self.collector = make_collector(recipe, policy, self.env)
        self.estimator = self._estimator_trainer()  # before compiling: it copies networks
        if recipe.train.compile:  # after the collector: worker processes keep eager copies
            own = self.estimator.networks() if self.estimator is not None else []
            count = compile_networks(self.agent.policy, *self.agent.modules().values(), *own)
            log.info("compiling %d networks (torch.compile): the first iterations are slower", count)
        anchor = None
        if recipe.ppo.teacher_action_weight > 0:
            anchor = TeacherAnchor(actor_mean(self.agent.actor), actor_mean(self.agent.teacher), self.agent.encoder)
        teacher = recipe.stage == "teacher"
        self.ppo = PPO(self.agent.actor, self.agent.critic, recipe.ppo, self.device,
                       encoder=self.agent.encoder if teacher else None, anchor=anchor,
                       mean=actor_mean(self.agent.actor) if teacher else None)
        self.normalized = normalized_nets(self.agent.policy, self.agent.critic)
        if recipe.stage == "student":  # frozen as the teacher left them; a new estimator still learns its statistics
            new = {id(m) for m in self.agent.estimator.modules()} if self.fresh_estimator else set()
            for net, _ in self.normalized:
                net.normalizer.freeze(id(net) not in new)
        self.frames_per_batch = num_envs * recipe.ppo.steps_per_env
        self.iteration = 0
        self.log = RunLog(self.run_dir / "metrics.csv")
        if resume:
            self._resume(pathlib.Path(resume_from) if resume_from is not None else self.ckpt_dir / "latest.pt")
        else:
            self.log.truncate(0)
        # the resolved recipe, overrides of a resume included (what the next --resume starts from)
        (self.run_dir / "config.yaml").write_text(yaml.safe_dump(to_dict(recipe), sort_keys=False))
        self._batches = iter(self.collector)
        self._stop_requested = False

    # ------------------------------------------------------------------ setup
    def _build_agent(self, spec, action_spec, initialise: bool) -> Agent:
        """The recipe's agent; with ``initialise``, a fine-tune's networks come from train.init_checkpoint."""
        recipe = self.recipe
        if recipe.stage != "student":
            agent = build_agent(recipe.stage, spec, action_spec, recipe.model)
            if initialise and recipe.train.init_checkpoint:
                self._init_from(agent, recipe.train.init_checkpoint)
            return agent
        path = recipe.train.teacher_checkpoint
        if not pathlib.Path(path).is_file():
            raise CheckpointError(f"teacher checkpoint {path!r} does not exist (train the teacher recipe first, or "
                                  f"set train.teacher_checkpoint=PATH)")
        teacher, teacher_recipe, _ = load_agent_from(path, spec, action_spec)
        if teacher_recipe.stage != "teacher":
            raise CheckpointError(f"{path!r} is a {teacher_recipe.stage!r} checkpoint, the student needs a teacher's")
        log.info("student initialised from the teacher %s", path)
        estimator = self._student_estimator(teacher_recipe, spec)
        self.fresh_estimator = estimator is not None
        if self.fresh_estimator and recipe.estimator_training.frozen and recipe.estimator_training.adapt_iterations == 0:
            raise ConfigError(f"estimator_training.frozen keeps the teacher's estimator, but the teacher {path!r} has "
                              f"one reading {list(teacher_recipe.model.estimator.history_keys)} and the student's reads "
                              f"{list(recipe.model.estimator.history_keys)}: a new estimator has to be trained first "
                              f"(estimator_training.adapt_iterations > 0: frozen holds it fixed after that phase)")
        if self.fresh_estimator and recipe.estimator_training.adapt_iterations == 0:
            raise ConfigError(f"the teacher {path!r} has an estimator reading {list(teacher_recipe.model.estimator.history_keys)}, "
                              f"the student's reads {list(recipe.model.estimator.history_keys)}: its new estimator needs an "
                              f"estimator-only phase before PPO (estimator_training.adapt_iterations > 0, e.g. 220 with "
                              f"teacher_rollout_iterations=40), or a teacher whose estimator reads the student's inputs "
                              f"(facet_teacher_roa)")
        return student_agent(teacher, action_spec, estimator)

    def _init_from(self, agent: Agent, path: str) -> None:
        """Load the networks (normalisers included) of checkpoint ``path``, of this recipe's stage, into ``agent``
        (the estimator from train.init_estimator when it is set)."""
        ckpt = load_checkpoint(path)
        if ckpt.get("stage") != self.recipe.stage:
            raise CheckpointError(f"train.init_checkpoint {path!r} is a {ckpt.get('stage')!r} checkpoint, "
                                  f"this recipe's stage is {self.recipe.stage!r}")
        estimator_path = self.recipe.train.init_estimator
        _load_modules(agent, ckpt, path, skip=("estimator",) if estimator_path else ())
        log.info("networks initialised from %s (its iteration %s)", path, ckpt.get("iteration"))
        if estimator_path:
            self._init_estimator_from(agent, estimator_path)

    def _init_estimator_from(self, agent: Agent, path: str) -> None:
        ckpt = load_checkpoint(path)
        if "estimator" not in ckpt.get("modules", {}):
            raise CheckpointError(f"train.init_estimator {path!r} holds no estimator")
        theirs, mine = to_dict(from_dict(Recipe, ckpt["recipe"]).model.estimator), to_dict(self.recipe.model.estimator)
        differ = {k: (theirs[k], mine.get(k)) for k in theirs if theirs[k] != mine.get(k)}
        if differ:
            named = ", ".join(f"{k} {a} (this recipe: {b})" for k, (a, b) in differ.items())
            raise ConfigError(f"train.init_estimator {path!r}: its estimator's model.estimator differs in {named}; "
                              f"set model.estimator to match it")
        agent.estimator.load_state_dict(ckpt["modules"]["estimator"])  # the same model.estimator: the same shapes
        log.info("estimator initialised from %s (a %s checkpoint, iteration %s)", path, ckpt.get("stage"),
                 ckpt.get("iteration"))

    def _student_estimator(self, teacher_recipe: Recipe, spec):
        """A fresh estimator when the student's reads other inputs than the teacher's (else None: the teacher's)."""
        mine, theirs = self.recipe.model.estimator, teacher_recipe.model.estimator
        if to_dict(mine) == to_dict(theirs):
            return None
        for name in ("priv_keys", "latent_dim", "encoder"):  # what the latent (the estimator's target) depends on
            if getattr(mine, name) != getattr(theirs, name):
                raise ConfigError(f"model.estimator.{name} of the student ({getattr(mine, name)}) differs from its "
                                  f"teacher's ({getattr(theirs, name)}): the estimator's target is the teacher's latent")
        log.info("the student's estimator reads %s (the teacher's: %s): a new estimator is trained",
                 list(mine.history_keys), list(theirs.history_keys))
        return make_estimator(spec, dataclasses.replace(mine, targets=None))

    def _estimator_trainer(self) -> EstimatorTrainer | None:
        agent, stage, cfg = self.agent, self.recipe.stage, self.recipe.estimator_training
        if agent.estimator is None or (cfg.frozen and cfg.adapt_iterations == 0):
            return None
        target = explicit_target(self.recipe.model.estimator.targets) if stage == "concurrent" else latent_target(agent.encoder)
        matching = ActionMatching(actor_mean(agent.teacher), "priv_latent") if cfg.action_weight > 0 else None
        quantity = {"targets": Target(REFERENCE_KEYS, reference_targets), "lag": Target(LAG_KEYS, reference_lag)}
        probe = LatentProbe(quantity[cfg.reference_quantity]) if cfg.reference_weight > 0 else None
        return EstimatorTrainer(agent.estimator, target, cfg, matching, probe)

    def _optimizers(self) -> dict[str, torch.optim.Optimizer]:
        out = {"ppo": self.ppo.optimizer}
        if self.estimator is not None:
            out["estimator"] = self.estimator.optimizer
        return out

    def _trained_estimator(self) -> nn.Module | None:
        """The optimiser's copy of the estimator when the agent's is its average (else None)."""
        if self.estimator is None or self.estimator.trained is self.estimator.estimator:
            return None
        return self.estimator.trained

    # ------------------------------------------------------------------ checkpoints
    def state(self) -> dict[str, Any]:
        exact = self.env is not None
        return {
            "format": CHECKPOINT_FORMAT,
            "recipe": to_dict(self.recipe),
            "stage": self.recipe.stage,
            "iteration": self.iteration,
            "frames": self.iteration * self.frames_per_batch,
            "modules": {k: m.state_dict() for k, m in self.agent.modules().items()},
            "optimizers": {k: o.state_dict() for k, o in self._optimizers().items()},
            # with estimator_training.ema_rate the optimiser's copy; "modules" hold the average
            "estimator_trained": None if (trained := self._trained_estimator()) is None else trained.state_dict(),
            # with estimator_training.aggregate > 1 the batches the estimator trains on besides the next one
            "estimator_kept": None if self.estimator is None else self.estimator.kept_state(),
            "rng": rng_state(env_generators(self.env) if exact else None),
            # the collector keeps the next step's input in a private attribute; TorchRL offers no public handle
            "env": {"sim": self.env.base_env.snapshot(), "carrier": self.collector._carrier.cpu(),
                    "counters": transform_counters(self.env)} if exact else None,
        }

    def save(self, name: str = "latest.pt", keep: bool = False) -> pathlib.Path:
        """Write the checkpoint ``name`` (and, with ``keep``, the same as ``iter_NNNNNN.pt``); returns ``name``'s path."""
        state = self.state()
        path = save_checkpoint(self.ckpt_dir / name, state)
        if keep:
            save_checkpoint(self.ckpt_dir / f"iter_{self.iteration:06d}.pt", state)
        self.log.flush()
        return path

    def _resume(self, path: pathlib.Path) -> None:
        ckpt = load_checkpoint(path)
        if ckpt.get("policy_only"):
            raise CheckpointError(f"{str(path)!r} is a policy checkpoint (networks only, as facet-trl export writes "
                                  f"them): it cannot resume a run")
        _load_modules(self.agent, ckpt, path)
        for name, opt in self._optimizers().items():
            if name == "estimator" and name not in ckpt["optimizers"]:  # its run held the estimator fixed
                log.info("%s held the estimator fixed: its training starts here with a fresh optimiser", path.name)
                continue
            opt.load_state_dict(ckpt["optimizers"][name])
        trained, saved = self._trained_estimator(), ckpt.get("estimator_trained")
        if (trained is None) != (saved is None):
            raise CheckpointError(f"{str(path)!r}: estimator_training.ema_rate differs from this run's (an averaged "
                                  f"estimator in the checkpoint: {saved is not None}, in this run: {trained is not None})")
        if trained is not None:
            trained.load_state_dict(saved)
        if self.estimator is not None:
            try:
                self.estimator.load_kept_state(ckpt.get("estimator_kept") or [])
            except ValueError as err:
                raise CheckpointError(f"{str(path)!r}: {err} (estimator_training.aggregate differs from the "
                                      f"checkpoint's run)") from err
        self.iteration = int(ckpt["iteration"])
        if ckpt["env"] is not None and self.env is not None:
            self.env.base_env.restore(ckpt["env"]["sim"])
            self.collector._carrier.update(ckpt["env"]["carrier"].to(self.collector._carrier.device))
            set_transform_counters(self.env, ckpt["env"]["counters"])
            set_rng_state(ckpt["rng"], env_generators(self.env))
        else:
            log.warning("resuming a multi-process run: the envs restart, the rest continues")
            set_rng_state(ckpt["rng"])
        self.log.truncate(self.iteration)
        log.info("resumed %s at iteration %d", path, self.iteration)

    # ------------------------------------------------------------------ loop
    def step(self) -> dict[str, float]:
        """One iteration: collect a batch, PPO and estimator updates, normaliser update."""
        # the networks' fp32 matrix products (the env's one, a 0/1 contact mask, is exact in bf16 too)
        with fp32_matmul(self.recipe.train.fp32_matmul, self.device):
            t0 = time.perf_counter()
            batch = self._collect()
            t1 = time.perf_counter()
            metrics = self._update(batch)
        t2 = time.perf_counter()
        self.iteration += 1
        row = {"iteration": self.iteration, "frames": self.iteration * self.frames_per_batch,
               "frames_per_s": self.frames_per_batch / (t2 - t0), "collect_s": t1 - t0, "update_s": t2 - t1}
        row.update(batch_statistics(batch))
        row.update(metrics)
        self.log.append(row)
        return row

    def _collect(self) -> TensorDictBase:
        if self.switch is not None:
            teacher_rollout = self.iteration < self.recipe.estimator_training.teacher_rollout_iterations
            if bool(self.switch.use_first) != teacher_rollout:
                self.switch.set_first(teacher_rollout)
                if self.env is None:
                    self.collector.update_policy_weights_()
        return next(self._batches).to(self.device)

    def _update(self, batch: TensorDictBase) -> dict[str, float]:
        self.ppo.set_progress(self.iteration / self.recipe.train.iterations)
        cfg = self.recipe.estimator_training
        adapting = self.iteration < cfg.adapt_iterations  # the estimator alone
        if cfg.frozen and cfg.adapt_iterations > 0 and not adapting:  # its phase is over: held fixed from now on
            self._hold_estimator()
        metrics = {} if adapting else self.ppo.update(batch)
        if self.estimator is not None and (adapting or (not cfg.frozen and self.iteration % cfg.every == 0)):
            metrics.update(self.estimator.update(batch))
        update_normalizers(self.normalized, batch)
        if self.env is None:  # worker processes hold copies of the policy: send them the new weights and statistics
            self.collector.update_policy_weights_()
        return metrics

    def _hold_estimator(self) -> None:
        """Freeze a new estimator's normalisers and drop its kept batches (no longer trained on; idempotent, so a
        run resumed past the phase from a checkpoint without the freeze is held too)."""
        mine = {id(m) for m in self.agent.estimator.modules()}
        for net, _ in self.normalized:
            if id(net) in mine:
                net.normalizer.freeze()
        self.estimator.load_kept_state([])

    def request_stop(self, *_: Any) -> None:
        if self._stop_requested:
            raise KeyboardInterrupt
        self._stop_requested = True
        log.warning("stopping after this iteration (Ctrl-C again to stop at once)")

    def train(self) -> pathlib.Path:
        """Run to ``train.iterations``; returns the final checkpoint's path."""
        cfg = self.recipe.train
        previous = signal.signal(signal.SIGINT, self.request_stop)
        bar = tqdm(total=cfg.iterations, initial=self.iteration, unit="it", desc=self.run_dir.name, dynamic_ncols=True)
        last_good = self.ckpt_dir / "latest.pt"
        try:
            while self.iteration < cfg.iterations and not self._stop_requested:
                try:
                    row = self.step()
                except NonFiniteLossError as err:
                    raise TrainingStopped(f"{err} at iteration {self.iteration + 1}; the last good checkpoint is "
                                          f"{last_good if last_good.is_file() else 'none (none was written yet)'}") from err
                bar.update(1)
                bar.set_postfix(fps=f"{row['frames_per_s']:.0f}", ret=f"{row['episode_return']:.2f}")
                if self.iteration % cfg.checkpoint_every == 0:
                    self.save(keep=cfg.keep_checkpoints)
                    self.plot()
            if self._stop_requested:
                path = self.save()
                log.info("interrupted: checkpoint %s (iteration %d); continue with --resume %s", path,
                         self.iteration, self.run_dir)
                return path
            path = self.save()
            path = save_checkpoint(self.ckpt_dir / "final.pt", self.state())
            self.plot()
            return path
        finally:
            bar.close()
            signal.signal(signal.SIGINT, previous)
            self.log.flush()

    def plot(self) -> pathlib.Path | None:
        return self.log.plot(self.run_dir / "curves.png", title=f"{self.run_dir.name} ({self.recipe.stage})")

    def evaluate(self) -> dict[str, float] | None:
        """The recipe's end-of-run check (``evaluation``), written to eval.json."""
        cfg = self.recipe.evaluation
        if cfg.steps <= 0:
            return None
        env = TrainingEnvFactory(self.recipe, cfg.num_envs, seed_offset=12345, check=True)()
        try:
            result = evaluate_scenes(env, self.agent.policy, cfg.steps, cfg.velocity, cfg.kp)
        finally:
            env.close()
        (self.run_dir / "eval.json").write_text(json.dumps(result, indent=2))
        return result

    def close(self) -> None:
        self.collector.shutdown()
        self._detach_log()

    def _detach_log(self) -> None:
        logging.getLogger("facet_trl").removeHandler(self._log_handler)
        self._log_handler.close()


def batch_statistics(batch: TensorDictBase) -> dict[str, float]:
    """Episode return/length of the episodes that ended in ``batch``, falls, and per-step rewards."""
    nxt = batch["next"]
    done = nxt["done"].squeeze(-1)
    ended = int(done.sum())
    out = {
        "reward": float(nxt["reward"].mean()),
        "episodes_ended": ended,
        "falls": int(nxt["terminated"].sum()),
        "episode_return": float(nxt["episode_reward"][done].mean()) if ended else math.nan,
        "episode_length": float(nxt["step_count"][done].float().mean()) if ended else math.nan,
    }
    if "reward_terms" in nxt.keys():
        for key, value in nxt["reward_terms"].items():
            out[f"reward_terms/{key}"] = float(value.mean())
    if "scale" in batch.keys():
        out["action_std"] = float(batch["scale"].mean())
    return out
