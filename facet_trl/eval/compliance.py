"""Compliance and pulling (paper §5, FACET policies).

* ``compliance``: compliant mode (Kp = 0, Kd from the training range), a constant
  horizontal push of a few newtons: a mass-damper settles at the steady speed ``F / Kd``;
  measured speed along the push against that prediction.
* ``pull``: position mode with a high Kp and setpoint offsets Δx such that the commanded
  pull ``Kp·Δx`` rises to 100 N, against a horizontal tether (a stiff spring to the start
  position, :class:`~facet_trl.transforms.virtual_wall.VirtualWall` at distance 0). The
  tether force at equilibrium is ``Kp k Δx / (Kp + k)`` for a tether of stiffness k;
  reported per level with the survival, and the largest force held.
"""

from __future__ import annotations

import dataclasses
import pathlib

import pandas as pd
import torch

from facet_trl.eval.figures import save, subplots
from facet_trl.eval.policies import EvalPolicy, rollout
from facet_trl.eval.scenes import failure_free
from facet_trl.eval.wall import WallConfig, add_wall
from facet_trl.transforms import ExternalForces, FixedCommand, ImpedanceCommand, ScriptedForce


def steady_speed(pos_xy: torch.Tensor, direction: torch.Tensor, dt: float, since: int) -> torch.Tensor:
    """[N] mean speed along ``direction`` [N, 2] of positions [N, T, 2] from step ``since`` on (end-to-end slope)."""
    along = (pos_xy * direction[:, None]).sum(-1)
    return (along[:, -1] - along[:, since]) / ((along.shape[1] - 1 - since) * dt)


@dataclasses.dataclass
class ComplianceConfig:
    forces: tuple[float, ...] = (5.0, 10.0)
    kds: tuple[float, ...] = (6.0, 8.0, 11.0)
    mass: float = 1.0
    start: float = 1.0
    seconds: float = 6.0
    num_envs: int = 64
    seed: int = 0


def run_compliance(policy: EvalPolicy, cfg: ComplianceConfig) -> pd.DataFrame:
    steps = policy.steps(cfg.seconds)
    env = policy.make_env(cfg.num_envs, {"env": {"max_episode_steps": steps + 10}}, seed=cfg.seed)
    command = env.transform_of(ImpedanceCommand)
    forces = env.transform_of(ExternalForces)
    ratio = command.cfg.damping_ratio
    rows = []
    for kd in cfg.kds:
        # compliant mode keeps Kd = ratio * sqrt(kp) of the kp it is given and sets Kp to 0
        command.set_fixed(FixedCommand("compliant", kp=(kd / ratio) ** 2, mass=cfg.mass))
        for force in cfg.forces:
            forces.set_script(ScriptedForce("constant", start=cfg.start, duration=cfg.seconds, vector=(force, 0.0, 0.0)))
            env.set_seed(cfg.seed)
            out = rollout(policy, env, steps, f"compliance Kd {kd:g} F {force:g} N")
            yaw = out["base_yaw"][:, 0, 0]
            direction = torch.stack([torch.cos(yaw), torch.sin(yaw)], -1)
            half = steps // 2
            speed = steady_speed(out["next", "base_pos_w"][..., :2], direction, env.base_env.dt, half)
            alive = failure_free(out)
            measured = float(speed[alive].mean()) if alive.any() else float("nan")
            predicted = force / kd
            rows.append({"policy": policy.name, "kd": kd, "force_N": force, "predicted_speed": predicted,
                         "measured_speed": measured, "ratio": measured / predicted, "survival": float(alive.float().mean())})
    env.close()
    return pd.DataFrame(rows)


@dataclasses.dataclass
class PullConfig:
    kp: float = 32.0
    pulls: tuple[float, ...] = (20.0, 40.0, 60.0, 80.0, 100.0)  # commanded Kp * offset, N
    tether_stiffness: float = 500.0
    tether_damping: float = 20.0
    seconds: float = 5.0
    num_envs: int = 64
    seed: int = 0


def run_pull(policy: EvalPolicy, cfg: PullConfig) -> pd.DataFrame:
    steps = policy.steps(cfg.seconds)
    env = policy.make_env(cfg.num_envs, {"env": {"max_episode_steps": steps + 10}}, seed=cfg.seed)
    add_wall(env, WallConfig(distance=0.0, stiffness=cfg.tether_stiffness, damping=cfg.tether_damping))
    command = env.transform_of(ImpedanceCommand)
    k, rows = cfg.tether_stiffness, []
    for pull in cfg.pulls:
        command.set_fixed(FixedCommand("position", kp=cfg.kp, offset=(pull / cfg.kp, 0.0)))
        env.set_seed(cfg.seed)
        out = rollout(policy, env, steps, f"pull {pull:g} N")
        tether = torch.linalg.vector_norm(out["next", "wall", "force"], dim=-1)[:, -int(1.0 / env.base_env.dt):].mean(-1)
        alive = failure_free(out)
        rows.append({"policy": policy.name, "kp": cfg.kp, "commanded_pull_N": pull,
                     "expected_tether_N": cfg.kp * k * (pull / cfg.kp) / (cfg.kp + k),
                     "tether_force_N": float(tether[alive].mean()) if alive.any() else float("nan"),
                     "survival": float(alive.float().mean())})
    env.close()
    return pd.DataFrame(rows)


def _plot(table: pd.DataFrame, x: str, ys: tuple[str, ...], title: str, out: pathlib.Path, xlabel: str, ylabel: str):
    fig, ax = subplots(figsize=(5.5, 4))
    for k, (name, rows) in enumerate(table.groupby("policy", sort=False)):
        for y in ys[:-1]:  # the references, the same for every policy: one legend entry each
            ax.plot(rows[x], rows[y], "k--", label=y if k == 0 else "_nolegend_")
        ax.plot(rows[x], rows[ys[-1]], "o-", label=f"{name}: {ys[-1]}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    save(fig, out)


def compliance_experiment(policies: list[EvalPolicy], cfg: ComplianceConfig, out_dir: pathlib.Path) -> pd.DataFrame:
    out_dir.mkdir(parents=True, exist_ok=True)
    table = pd.concat([run_compliance(p, cfg) for p in policies if p.task == "facet"], ignore_index=True)
    table.to_csv(out_dir / "compliance.csv", index=False)
    _plot(table.sort_values("predicted_speed"), "predicted_speed", ("predicted_speed", "measured_speed"),
          "compliant mode: constant push", out_dir / "compliance.png", "predicted F/Kd (m/s)", "speed (m/s)")
    return table


def pull_experiment(policies: list[EvalPolicy], cfg: PullConfig, out_dir: pathlib.Path) -> pd.DataFrame:
    out_dir.mkdir(parents=True, exist_ok=True)
    table = pd.concat([run_pull(p, cfg) for p in policies if p.task == "facet"], ignore_index=True)
    table.to_csv(out_dir / "pull.csv", index=False)
    _plot(table, "commanded_pull_N", ("expected_tether_N", "tether_force_N"), f"pulling a tether (Kp {cfg.kp:g})",
          out_dir / "pull.png", "commanded Kp·Δx (N)", "tether force (N)")
    return table
