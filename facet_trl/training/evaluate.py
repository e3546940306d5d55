"""A short deterministic check of a trained policy: stand at a held setpoint, then walk at
one fixed velocity command.

This is the end-of-run check of a recipe (``evaluation.steps > 0``), not the paper's
evaluation suite: for each scene it reports the mean forward speed (over the second
half), the fraction of envs that never fell, and the mean reward and reward terms.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from facet_trl.transforms import FixedCommand, ImpedanceCommand


def summarize_walk(rollout: TensorDictBase, velocity: float) -> dict[str, float]:
    """Speed, survival and rewards of a ``[N, T]`` rollout under a fixed forward ``velocity`` command."""
    nxt = rollout["next"]
    half = rollout.shape[1] // 2
    forward = nxt["base_lin_vel_b"][:, half:, 0]
    fell = nxt["terminated"].squeeze(-1).any(-1)
    out = {
        "command_velocity": velocity,
        "forward_velocity": float(forward.mean()),
        "survival": float((~fell).float().mean()),
        "reward": float(nxt["reward"].mean()),
    }
    if "reward_terms" in nxt.keys():
        for key, value in nxt["reward_terms"].items():
            out[f"reward_terms/{key}"] = float(value.mean())
    return out


def evaluate_scenes(env: EnvBase, policy, steps: int, velocity: float = 1.0, kp: float = 16.0) -> dict[str, float]:
    """Run ``policy`` (its mean action) for ``steps`` control steps holding a setpoint (``stand/*``: position
    mode, zero offset) and under a fixed forward velocity command (``walk/*``), each from fresh episodes."""
    scenes = {
        "stand": (FixedCommand(mode="position", kp=kp, offset=(0.0, 0.0)), 0.0),
        "walk": (FixedCommand(mode="velocity", kp=kp, velocity=(velocity, 0.0)), velocity),
    }
    out = {}
    for name, (command, target) in scenes.items():
        env.transform_of(ImpedanceCommand).set_fixed(command)
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            rollout = env.rollout(steps, policy, break_when_any_done=False)
        out.update({f"{name}/{k}": v for k, v in summarize_walk(rollout, target).items()})
    env.transform_of(ImpedanceCommand).set_fixed(None)
    return out
