"""Export a trained policy for deployment: ONNX + TorchScript + a JSON description, and a
policy checkpoint (the networks and recipe without the resume state, a fifth of a run's
checkpoint) for ``facet-trl eval`` / ``play`` and as a student's teacher.

:class:`DeployedPolicy` is the policy as plain tensors in, tensors out: observation
inputs (for a student ``command`` [B, 27] and ``policy`` [B, 117]), and for recurrent
policies ``is_init`` [B] (bool) and ``estimator_hx`` [B, 1, H]; outputs ``action``
[B, 12] (the mean action) and ``next_estimator_hx``. The input normalisers and the GRU
are inside the graph. The JSON follows the released policies' JSON (``onnx.meta.in_keys``
/ ``out_keys`` / ``in_shapes``, ``action_scale``, ``stiffness``, ``damping``) and adds
the joint order, default pose, torque limits, control period, action filter and the
observation layout. A teacher (or a velocity baseline reading ``vel``) exports too, but reads
privileged inputs (groups of simulator state: ``priv``, ``ext``, ``vel``) that only a
simulator has; the JSON says so.
"""

from __future__ import annotations

import json
import pathlib

import torch
from torch import nn

from facet_trl.config import from_dict, to_dict
from facet_trl.envs.robots import get_robot
from facet_trl.eval.policies import load_policy
from facet_trl.training.checkpoint import load_checkpoint, policy_state, save_checkpoint
from facet_trl.training.config import Recipe

PRODUCED = ("priv_latent", "priv_estimate")


class DeployedPolicy(nn.Module):
    """The mean action of a trained agent's policy as a function of tensors (see module docstring)."""

    def __init__(self, policy_module: nn.Module):
        super().__init__()
        modules = list(policy_module.module) if hasattr(policy_module, "module") else [policy_module]
        self.features = self.gru = self.head = self.encoder = None
        actor = modules[-1]
        if len(modules) == 2:  # estimator, then actor
            est = modules[0].module
            self.features, self.history_keys = est[0].module, list(est[0].in_keys)
            self.gru, self.head = est[1].gru, est[2].module
        seq = list(actor.module[0].module)  # ProbabilisticActor -> (pre..., mean, scale)
        if len(seq) == 3:  # the teacher's encoder runs first
            self.encoder, self.priv_keys = seq[0].module, list(seq[0].in_keys)
        self.mean, self.actor_keys = seq[-2].module, list(seq[-2].in_keys)
        keys = [k for k in self.actor_keys if k not in PRODUCED]
        if self.features is not None:
            keys += [k for k in self.history_keys if k not in keys]
        if self.encoder is not None:
            keys += [k for k in self.priv_keys if k not in keys]
        self.obs_keys = keys
        self.recurrent = self.gru is not None
        self.input_names = keys + (["is_init", "estimator_hx"] if self.recurrent else [])
        self.output_names = ["action"] + (["next_estimator_hx"] if self.recurrent else [])

    def forward(self, *inputs: torch.Tensor):
        named = dict(zip(self.input_names, inputs))
        produced = {}
        hx_next = None
        if self.recurrent:
            hx = named["estimator_hx"] * (~named["is_init"]).to(named["estimator_hx"].dtype).reshape(-1, 1, 1)
            feat = self.features(*[named[k] for k in self.history_keys])
            out, h = self.gru(feat.unsqueeze(1), hx.transpose(0, 1).contiguous())
            produced["priv_estimate"] = self.head(out[:, 0])
            hx_next = h.transpose(0, 1)
        if self.encoder is not None:
            produced["priv_latent"] = self.encoder(*[named[k] for k in self.priv_keys])
        action = self.mean(*[produced[k] if k in produced else named[k] for k in self.actor_keys])
        return (action, hx_next) if self.recurrent else action


def example_inputs(deployed: DeployedPolicy, spec_dims: dict[str, int], hidden: int | None, batch: int = 1, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    inputs = [torch.randn(batch, spec_dims[k], generator=g) for k in deployed.obs_keys]
    if deployed.recurrent:
        inputs += [torch.zeros(batch, dtype=torch.bool), torch.randn(batch, 1, hidden, generator=g)]
    return inputs


def export_checkpoint(path: str | pathlib.Path, out_dir: str | pathlib.Path | None = None, name: str | None = None,
                      torchscript: bool = True) -> dict[str, pathlib.Path]:
    """Write ``NAME.onnx``, ``NAME.ts`` (TorchScript, unless ``torchscript`` is False), ``NAME.json`` and the
    policy checkpoint ``NAME.pt`` next to the checkpoint (or into ``out_dir``); ``NAME`` defaults to its stem."""
    path = pathlib.Path(path)
    ckpt = load_checkpoint(path)
    recipe = from_dict(Recipe, ckpt["recipe"])
    policy = load_policy(path)
    env = policy.make_env(1)
    dims = {k: int(env.observation_spec[k].shape[-1]) for k in env.observation_spec.keys(True, True)
            if isinstance(k, str)}
    env.close()
    deployed = DeployedPolicy(policy.module).eval()
    hidden = policy.estimator_hidden
    inputs = example_inputs(deployed, dims, hidden)
    out_dir = pathlib.Path(out_dir) if out_dir is not None else path.parent
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = name or path.stem
    files = {"onnx": out_dir / f"{stem}.onnx", "json": out_dir / f"{stem}.json", "checkpoint": out_dir / f"{stem}.pt"}
    if torchscript:
        files["torchscript"] = out_dir / f"{stem}.ts"
    with torch.no_grad():
        torch.onnx.export(deployed, tuple(inputs), str(files["onnx"]), input_names=deployed.input_names,
                          output_names=deployed.output_names, dynamo=False,
                          dynamic_axes={n: {0: "batch"} for n in deployed.input_names + deployed.output_names})
        if torchscript:
            torch.jit.trace(deployed, tuple(inputs)).save(str(files["torchscript"]))
    if files["checkpoint"].resolve() != path.resolve():
        save_checkpoint(files["checkpoint"], policy_state(ckpt))
    robot = get_robot(recipe.env.env.robot)
    shapes = [[1, dims[k]] for k in deployed.obs_keys] + ([[1], [1, 1, hidden]] if deployed.recurrent else [])
    meta = {
        "onnx": {"meta": {"in_keys": deployed.input_names, "out_keys": deployed.output_names, "in_shapes": [shapes]},
                 "path": files["onnx"].name},
        "checkpoint": files["checkpoint"].name,
        "action_scale": robot.action_scale,
        "stiffness": robot.kp[0],
        "damping": robot.kd[0],
        "robot": robot.name,
        "joint_names": list(robot.joint_names),
        "default_joint_pos": list(robot.default_joint_pos),
        "kp": list(robot.kp),
        "kd": list(robot.kd),
        "torque_limits": list(robot.torque_limits),
        "control_dt": 0.02,
        "action": "q_target = default_joint_pos + action_scale * action, after the action filter",
        "action_filter": {"where": recipe.env.env.action_filter, "alpha": recipe.env.env.action_alpha},
        "stage": recipe.stage,
        "privileged_inputs": [k for k in deployed.obs_keys if k in recipe.env.observations.simulator_only()],
        "observations": to_dict(recipe.env.observations),
        "command": to_dict(recipe.env.command),
        "iteration": ckpt["iteration"],
        "frames": ckpt["frames"],
    }
    files["json"].write_text(json.dumps(meta, indent=2))
    return files


@torch.no_grad()
def onnx_parity(checkpoint: str | pathlib.Path, onnx_path: str | pathlib.Path, num_envs: int = 4, steps: int = 50) -> float:
    """Max |action difference| between onnxruntime on the exported graph and the TorchRL policy, over ``steps``
    steps of ``num_envs`` envs of the policy's env (recurrent state carried, episodes restarting)."""
    import numpy as np
    import onnxruntime as ort

    from facet_trl.eval.policies import deterministic

    policy = load_policy(checkpoint)
    deployed = DeployedPolicy(policy.module).eval()
    session = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    env = policy.make_env(num_envs, {"env": {"max_episode_steps": 20}})
    td = env.reset()
    hx = np.zeros((num_envs, 1, policy.estimator_hidden or 1), np.float32)
    worst = 0.0
    with deterministic():
        for _ in range(steps):
            td = policy(td)
            feed = {k: td[k].numpy() for k in deployed.obs_keys}
            if deployed.recurrent:
                feed["is_init"] = td["is_init"].reshape(num_envs).numpy()
                feed["estimator_hx"] = hx
            out = session.run(None, feed)
            worst = max(worst, float(np.abs(out[0] - td["action"].numpy()).max()))
            if deployed.recurrent:
                hx = out[1]
            td = env.step_and_maybe_reset(td)[1]
    env.close()
    return worst
