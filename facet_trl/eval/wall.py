"""Soft collision (paper §5): walk at 1.5 m/s into a virtual spring-damper wall.

The collision impulse of an env is ``∫|F_wall| dt`` over the ``window`` (0.5 s) after its
first wall contact. FACET policies are swept over Kp (fixed-velocity mode); velocity
policies run once with their velocity command. The distribution over envs is reported
(CSV of every env, summary CSV) and drawn as a box plot.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib

import pandas as pd
import torch

from facet_trl.eval.figures import save, subplots
from facet_trl.eval.policies import EvalPolicy, rollout
from facet_trl.transforms import ExternalForces, FixedCommand, ImpedanceCommand
from facet_trl.transforms.virtual_wall import VirtualWall


@dataclasses.dataclass
class WallConfig:
    distance: float = 2.0
    stiffness: float = 700.0
    damping: float = 4.0
    velocity: float = 1.5
    kps: tuple[float, ...] = (8.0, 16.0, 24.0, 32.0)
    mass: float = 1.0
    seconds: float = 5.0
    window: float = 0.5
    num_envs: int = 64
    seed: int = 0


def collision_impulse(force: torch.Tensor, dt: float, window: float) -> torch.Tensor:
    """[N] ``∫|F| dt`` over ``window`` s from each env's first contact (NaN where it never touched); force [N, T, 3]."""
    mag = torch.linalg.vector_norm(force, dim=-1)
    touched = mag > 0
    first = touched.float().argmax(-1)
    steps = round(window / dt)
    t = torch.arange(mag.shape[1])
    inside = (t >= first[:, None]) & (t < first[:, None] + steps)
    impulse = (mag * inside).sum(-1) * dt
    return torch.where(touched.any(-1), impulse, torch.full_like(impulse, math.nan))


def add_wall(env, cfg: WallConfig) -> VirtualWall:
    wall = VirtualWall(cfg.distance, cfg.stiffness, cfg.damping)
    index = env.index_of(ExternalForces)
    env.insert_transform(index, wall)  # before ExternalForces: its inverse runs after it and adds to its force
    return wall


def run_wall(policy: EvalPolicy, cfg: WallConfig) -> pd.DataFrame:
    """One row per env and Kp: its collision impulse and whether it touched the wall."""
    steps = policy.steps(cfg.seconds)
    env = policy.make_env(cfg.num_envs, {"env": {"max_episode_steps": steps + 10}}, seed=cfg.seed)
    add_wall(env, cfg)
    command = env.transform_of(ImpedanceCommand)
    kps = cfg.kps if policy.task == "facet" else (math.nan,)
    rows = []
    for kp in kps:
        gain = 16.0 if math.isnan(kp) else kp
        command.set_fixed(FixedCommand("velocity", kp=gain, mass=cfg.mass, velocity=(cfg.velocity, 0.0)))
        env.set_seed(cfg.seed)
        out = rollout(policy, env, steps, f"wall Kp {gain:g}")
        impulse = collision_impulse(out["next", "wall", "force"], env.base_env.dt, cfg.window)
        peak = torch.linalg.vector_norm(out["next", "wall", "force"], dim=-1).max(-1).values
        fell = out["next", "terminated"].squeeze(-1).any(-1)
        for i in range(cfg.num_envs):
            rows.append({"policy": policy.name, "kp": kp, "env": i, "impulse_Ns": float(impulse[i]),
                         "peak_force_N": float(peak[i]), "touched": bool(torch.isfinite(impulse[i])), "fell": bool(fell[i])})
    env.close()
    return pd.DataFrame(rows)


def summarize_wall(per_env: pd.DataFrame) -> pd.DataFrame:
    groups = per_env.groupby(["policy", "kp"], sort=False, dropna=False)
    return groups.agg(median_impulse_Ns=("impulse_Ns", "median"), mean_impulse_Ns=("impulse_Ns", "mean"),
                      q25_Ns=("impulse_Ns", lambda x: x.quantile(0.25)), q75_Ns=("impulse_Ns", lambda x: x.quantile(0.75)),
                      touched=("touched", "sum"), fell=("fell", "sum"), envs=("env", "count")).reset_index()


def plot_wall(per_env: pd.DataFrame, out: pathlib.Path) -> None:
    labels, data = [], []
    for (name, kp), rows in per_env.groupby(["policy", "kp"], sort=False, dropna=False):
        labels.append(name if math.isnan(kp) else f"{name}\nKp {kp:g}")
        data.append(rows["impulse_Ns"].dropna().to_numpy())
    fig, ax = subplots(figsize=(1.4 * len(labels) + 2, 4))
    ax.boxplot(data, tick_labels=labels)
    ax.set_ylabel("collision impulse ∫|F| dt over 0.5 s (N·s)")
    ax.set_title("virtual wall at 1.5 m/s")
    ax.tick_params(axis="x", labelsize=7)
    ax.grid(alpha=0.3, axis="y")
    save(fig, out)


def wall_experiment(policies: list[EvalPolicy], cfg: WallConfig, out_dir: pathlib.Path) -> pd.DataFrame:
    out_dir.mkdir(parents=True, exist_ok=True)
    per_env = pd.concat([run_wall(p, cfg) for p in policies], ignore_index=True)
    per_env.to_csv(out_dir / "wall_per_env.csv", index=False)
    summary = summarize_wall(per_env)
    summary.to_csv(out_dir / "wall.csv", index=False)
    plot_wall(per_env, out_dir / "wall.png")
    return summary
