"""Policies the evaluation suite runs: our checkpoints and the authors' ONNX policies.

:func:`load_policy` takes a path: a ``.pt`` checkpoint of any stage, or a reference
policy (``.../facet_go2.onnx``, ``robust_go2.onnx``, ``vanilla_go2.onnx`` with its JSON
beside it). An :class:`EvalPolicy` knows the env it was made for (its training env
config, or the released policies' deployment settings), builds that env for an
experiment (:meth:`EvalPolicy.make_env`) and acts on its tensordicts (mean actions).
"""

from __future__ import annotations

import dataclasses
import logging
import pathlib
import time
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.envs import InitTracker
from tqdm import tqdm

from facet_trl.config import ConfigError, from_dict, to_dict
from facet_trl.envs.robots import get_robot
from facet_trl.facet_env import FacetEnv, FacetEnvConfig, make_facet_env
from facet_trl.modules import estimator_primer
from facet_trl.training.checkpoint import CheckpointError, load_checkpoint
from facet_trl.training.collection import ESTIMATOR_STAGES
from facet_trl.training.config import Recipe
from facet_trl.training.recipes import merge
from facet_trl.training.trainer import load_agent_from

log = logging.getLogger(__name__)

# the released policies' deployment (their README / reference facts §8): EMA alpha 0.8 once per control step,
# Kd = 1.8 sqrt(Kp); their training randomisation otherwise (action alpha held at the deployment value)
REFERENCE_ENV: dict[str, Any] = {
    "env": {"action_filter": "step", "action_alpha": 0.8, "randomization": {"enabled": True, "action_alpha": None}},
    "command": {"damping_ratio": 1.8},
}
# an evaluation env: no random force events, every episode from step 0
EVAL_DEFAULTS = {"forces": {"constant_prob": 0.0, "impulse_prob": 0.0, "spring_prob": 0.0, "wall_prob": 0.0},
                 "env": {"random_initial_episode_length": False}}


@dataclasses.dataclass
class EvalPolicy:
    """A policy and the env it runs in.

    Attributes:
        name: label in tables and plots.
        task: ``facet`` (impedance commands) or ``velocity`` (a velocity baseline).
        env_cfg: the env it was trained for / deployed in.
        module: a TensorDict callable writing ``action`` (run it under deterministic exploration).
        estimator_hidden: size of the recurrent state its env must prime (None: none).
    """

    name: str
    task: str
    env_cfg: FacetEnvConfig
    module: Any
    estimator_hidden: int | None = None

    @property
    def dt(self) -> float:
        """The control period (s) of its env: the robot's physics step times its substeps."""
        sim = get_robot(self.env_cfg.env.robot).sim
        return sim.timestep * sim.substeps

    def steps(self, seconds: float) -> int:
        """The number of control steps in ``seconds``."""
        return round(seconds / self.dt)

    def make_env(self, num_envs: int, overrides: dict[str, Any] | None = None, seed: int = 0) -> FacetEnv:
        """Its env with ``num_envs`` worlds and ``overrides`` (a FacetEnvConfig dict) applied, random
        force events off unless the overrides turn them on, every episode from step 0, ``is_init`` tracked."""
        data = merge(merge(to_dict(self.env_cfg), EVAL_DEFAULTS), overrides or {})
        data = merge(data, {"env": {"num_envs": num_envs}, "seed": seed})
        env = make_facet_env(from_dict(FacetEnvConfig, data))
        env.append_transform(InitTracker())
        if self.estimator_hidden is not None:
            env.append_transform(estimator_primer(self.estimator_hidden))
        return env

    def __call__(self, td: TensorDictBase) -> TensorDictBase:
        return self.module(td)


class _OnnxModule:
    """Adapts :class:`ReferencePolicy` to a TensorDict callable (its state restarts where ``is_init`` is set)."""

    def __init__(self, folder: pathlib.Path, name: str):
        self.folder, self.name, self.policy = folder, name, None

    def __call__(self, td: TensorDictBase) -> TensorDictBase:
        from facet_trl.eval.reference_policy import ReferencePolicy

        n = td.batch_size[0]
        if self.policy is None or len(self.policy.hx) != n:
            self.policy = ReferencePolicy(self.folder, self.name, n)
        if "is_init" in td.keys():
            self.policy.reset(td["is_init"].reshape(n).cpu().numpy())
        td["action"] = self.policy(td).to(td.device)
        return td


def load_policy(path: str | pathlib.Path, name: str | None = None) -> EvalPolicy:
    """The policy at ``path``: a checkpoint (``.pt``) or a reference ONNX policy (``NAME_go2.onnx``)."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise CheckpointError(f"policy {str(path)!r} does not exist")
    if path.suffix == ".onnx":
        ref = path.stem.removesuffix("_go2")
        if ref not in ("facet", "robust", "vanilla") or not path.with_suffix(".json").is_file():
            raise ConfigError(f"{path}: expected one of the reference policies (facet|robust|vanilla)_go2.onnx "
                              f"with its .json beside it")
        task = "facet" if ref == "facet" else "velocity"
        env_cfg = from_dict(FacetEnvConfig, merge(REFERENCE_ENV, {"task": task}))
        return EvalPolicy(name or f"{ref} (released)", task, env_cfg, _OnnxModule(path.parent, ref))
    recipe = from_dict(Recipe, load_checkpoint(path)["recipe"])
    probe = make_facet_env(dataclasses.replace(recipe.env, env=dataclasses.replace(recipe.env.env, num_envs=1)))
    probe.append_transform(InitTracker())
    hidden = recipe.model.estimator.hidden if recipe.stage in ESTIMATOR_STAGES else None
    if hidden is not None:
        probe.append_transform(estimator_primer(hidden))
    agent, _, _ = load_agent_from(path, probe.observation_spec, probe.action_spec)
    probe.close()
    agent.policy.eval()
    return EvalPolicy(name or default_label(path), recipe.env.task, recipe.env, agent.policy, hidden)


def default_label(path: pathlib.Path) -> str:
    """A checkpoint's label without ``LABEL=``: the run's name for ``RUN/checkpoints/X.pt``, else the file's stem."""
    return path.parent.parent.name if path.parent.name == "checkpoints" and path.parent.parent.name else path.stem


def policy_by_name(spec: str) -> EvalPolicy:
    """``PATH`` or ``LABEL=PATH`` (the label names it in tables and plots)."""
    label, sep, path = spec.partition("=")
    return load_policy(path, label) if sep else load_policy(spec)


def deterministic():
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    return set_exploration_type(ExplorationType.DETERMINISTIC)


@torch.no_grad()
def rollout(policy: EvalPolicy, env: FacetEnv, steps: int, what: str = "") -> TensorDictBase:
    """``steps`` control steps of ``policy`` in ``env`` from fresh episodes (envs that end restart).

    A progress bar (on a terminal) shows the steps and their ETA; each finished rollout is logged
    (``policy.name`` and ``what``, e.g. the experiment's condition)."""
    label = f"{policy.name} {what}".strip()
    start = time.perf_counter()
    with deterministic(), tqdm(total=steps, desc=label, unit="step", leave=False, disable=None) as bar:
        out = env.rollout(steps, policy, break_when_any_done=False, callback=lambda *_: bar.update())
    log.info("%s: %d steps x %d envs in %.0f s", label, steps, env.batch_size.numel(), time.perf_counter() - start)
    return out
