"""Soft collision (paper §5): walk at 1.5 m/s into a virtual spring-damper wall.

The collision impulse of an env is ``∫|F_wall| dt`` over the ``window`` (0.5 s) after its
first wall contact; its approach speed is the base's mean velocity along the wall's normal over
the ``window`` before that contact. FACET policies are swept over Kp (fixed-velocity mode); velocity
policies run once per commanded velocity. ``velocities`` sweeps the commanded speed (the paper:
1.5 m/s), so policies that walk at different speeds at the same command can be compared at the
same approach speed. The distribution over envs is reported (CSV of every env, summary CSV) and
drawn as a box plot next to the median impulse against the median approach speed.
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
    velocities: tuple[float, ...] = (1.5,)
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


def approach_speed(velocity: torch.Tensor, normal: torch.Tensor, force: torch.Tensor, dt: float,
                   window: float) -> torch.Tensor:
    """[N] mean base velocity along the wall's ``normal`` [N, 2] over ``window`` s before each env's first
    contact (NaN where it never touched or touched within the first step); ``velocity`` [N, T, 3], ``force`` [N, T, 3]."""
    along = (velocity[..., :2] * normal[:, None]).sum(-1)
    touched = torch.linalg.vector_norm(force, dim=-1) > 0
    first = touched.float().argmax(-1)
    t = torch.arange(along.shape[1])
    before = (t < first[:, None]) & (t >= first[:, None] - round(window / dt))
    speed = (along * before).sum(-1) / before.sum(-1).clamp_min(1)
    return torch.where(touched.any(-1) & before.any(-1), speed, torch.full_like(speed, math.nan))


def add_wall(env, cfg: WallConfig) -> VirtualWall:
    wall = VirtualWall(cfg.distance, cfg.stiffness, cfg.damping)
    index = env.index_of(ExternalForces)
    env.insert_transform(index, wall)  # before ExternalForces: its inverse runs after it and adds to its force
    return wall


def run_wall(policy: EvalPolicy, cfg: WallConfig) -> pd.DataFrame:
    """One row per env, Kp and commanded velocity: its collision impulse, approach speed and whether it touched the wall."""
    steps = policy.steps(cfg.seconds)
    env = policy.make_env(cfg.num_envs, {"env": {"max_episode_steps": steps + 10}}, seed=cfg.seed)
    add_wall(env, cfg)
    command = env.transform_of(ImpedanceCommand)
    kps = cfg.kps if policy.task == "facet" else (math.nan,)
    rows = []
    for velocity in cfg.velocities:
        for kp in kps:
            gain = 16.0 if math.isnan(kp) else kp
            command.set_fixed(FixedCommand("velocity", kp=gain, mass=cfg.mass, velocity=(velocity, 0.0)))
            env.set_seed(cfg.seed)
            out = rollout(policy, env, steps, f"wall {velocity:g} m/s Kp {gain:g}")
            force, dt = out["next", "wall", "force"], env.base_env.dt
            impulse = collision_impulse(force, dt, cfg.window)
            speed = approach_speed(out["next", "base_lin_vel_w"], out["wall", "normal"][:, 0], force, dt, cfg.window)
            peak = torch.linalg.vector_norm(force, dim=-1).max(-1).values
            fell = out["next", "terminated"].squeeze(-1).any(-1)
            for i in range(cfg.num_envs):
                rows.append({"policy": policy.name, "command_mps": velocity, "kp": kp, "env": i,
                             "impulse_Ns": float(impulse[i]), "approach_speed_mps": float(speed[i]),
                             "peak_force_N": float(peak[i]), "touched": bool(torch.isfinite(impulse[i])),
                             "fell": bool(fell[i])})
    env.close()
    return pd.DataFrame(rows)


def summarize_wall(per_env: pd.DataFrame) -> pd.DataFrame:
    groups = per_env.groupby(["policy", "command_mps", "kp"], sort=False, dropna=False)
    return groups.agg(median_impulse_Ns=("impulse_Ns", "median"), mean_impulse_Ns=("impulse_Ns", "mean"),
                      q25_Ns=("impulse_Ns", lambda x: x.quantile(0.25)), q75_Ns=("impulse_Ns", lambda x: x.quantile(0.75)),
                      median_approach_speed_mps=("approach_speed_mps", "median"),
                      touched=("touched", "sum"), fell=("fell", "sum"), envs=("env", "count")).reset_index()


def plot_wall(per_env: pd.DataFrame, summary: pd.DataFrame, out: pathlib.Path) -> None:
    """The median impulse (quartiles as bars) against the median approach speed; with one commanded velocity,
    the impulse's distribution per policy and Kp as a box plot beside it."""
    several = per_env["command_mps"].nunique() > 1
    commands = ", ".join(f"{v:g}" for v in per_env["command_mps"].unique())
    if several:
        fig, ax_v = subplots(figsize=(7, 4.5))
    else:
        groups = per_env.groupby(["policy", "kp"], sort=False, dropna=False)
        labels = [name if math.isnan(kp) else f"{name}\nKp {kp:g}" for name, kp in groups.groups]
        fig, (ax, ax_v) = subplots(1, 2, figsize=(1.4 * len(labels) + 7, 4), width_ratios=(1.4 * len(labels) + 2, 5))
        ax.boxplot([rows["impulse_Ns"].dropna().to_numpy() for _, rows in groups], tick_labels=labels)
        ax.set_ylabel("collision impulse ∫|F| dt over 0.5 s (N·s)")
        ax.set_title(f"virtual wall, commanded {commands} m/s")
        ax.tick_params(axis="x", labelsize=7)
        ax.grid(alpha=0.3, axis="y")
    for (name, kp), rows in summary.groupby(["policy", "kp"], sort=False, dropna=False):
        rows = rows.sort_values("median_approach_speed_mps")
        spread = [rows["median_impulse_Ns"] - rows["q25_Ns"], rows["q75_Ns"] - rows["median_impulse_Ns"]]
        ax_v.errorbar(rows["median_approach_speed_mps"], rows["median_impulse_Ns"], yerr=spread, fmt="o-", capsize=2,
                      label=name if math.isnan(kp) else f"{name} Kp {kp:g}")
    ax_v.set_xlabel("median approach speed (m/s)")
    ax_v.set_ylabel("median collision impulse (N·s), quartiles")
    if several:
        ax_v.set_title(f"virtual wall, commanded {commands} m/s")
    ax_v.grid(alpha=0.3)
    ax_v.legend(fontsize=6)
    save(fig, out)


def wall_experiment(policies: list[EvalPolicy], cfg: WallConfig, out_dir: pathlib.Path) -> pd.DataFrame:
    out_dir.mkdir(parents=True, exist_ok=True)
    per_env = pd.concat([run_wall(p, cfg) for p in policies], ignore_index=True)
    per_env.to_csv(out_dir / "wall_per_env.csv", index=False)
    summary = summarize_wall(per_env)
    summary.to_csv(out_dir / "wall.csv", index=False)
    plot_wall(per_env, summary, out_dir / "wall.png")
    return summary
