"""Walking at commanded speeds, with the training force distribution on.

FACET policies walk in fixed-velocity mode (Kp 12, m 2, as in the impulse experiment),
velocity policies get the same forward velocity as their command. Every policy runs under
the same random force events: FACET's training distribution (``ExternalForcesConfig``
defaults, at full rate from the start), or none (``forces: false``). Reported per
command: the mean forward speed (base frame, from ``since`` seconds on, over the envs
whose episode did not end), the fraction of envs whose episode did not end in the whole
run (``survival_rate``), and the mean force impulse the envs received.
"""

from __future__ import annotations

import dataclasses
import pathlib

import pandas as pd

from facet_trl.config import ConfigError, to_dict
from facet_trl.eval.figures import save, subplots
from facet_trl.eval.policies import EvalPolicy, rollout
from facet_trl.eval.scenes import commanded, impulse_integral, survived
from facet_trl.transforms import ExternalForcesConfig, FixedCommand, ImpedanceCommand


@dataclasses.dataclass
class WalkConfig:
    velocities: tuple[float, ...] = (0.5, 1.0, 1.5)
    seconds: float = 20.0
    since: float = 2.0
    forces: bool = True
    kp: float = 12.0
    mass: float = 2.0
    num_envs: int = 64
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.velocities:
            raise ConfigError("walk: velocities is empty")
        if not 0.0 <= self.since < self.seconds:
            raise ConfigError(f"walk: the speed is averaged from `since` ({self.since} s) to the end: "
                              f"it must be in [0, seconds) (seconds: {self.seconds})")


def walk_env_overrides(cfg: WalkConfig, steps: int) -> dict:
    overrides = {"env": {"max_episode_steps": steps + 10}}
    if cfg.forces:
        overrides["forces"] = {**to_dict(ExternalForcesConfig()), "curriculum_steps": 0}
    return overrides


def run_walk(policy: EvalPolicy, cfg: WalkConfig) -> pd.DataFrame:
    steps = policy.steps(cfg.seconds)
    env = policy.make_env(cfg.num_envs, walk_env_overrides(cfg, steps), seed=cfg.seed)
    command = env.transform_of(ImpedanceCommand)
    rows = []
    for velocity in cfg.velocities:
        command.set_fixed(FixedCommand("velocity", kp=cfg.kp, mass=cfg.mass, velocity=(velocity, 0.0)))
        env.set_seed(cfg.seed)
        out = rollout(policy, env, steps, f"walk {velocity:g} m/s")
        alive = survived(out)
        speed = commanded(out, env.base_env.dt, since=cfg.since)
        rows.append({
            "policy": policy.name, "command_mps": velocity,
            "forward_speed_mps": float(speed[alive].mean()) if alive.any() else float("nan"),
            "speed_error_mps": float((speed[alive] - velocity).abs().mean()) if alive.any() else float("nan"),
            "survival_rate": float(alive.float().mean()),
            "impulse_received_Ns": float(impulse_integral(out, env.base_env.dt).mean()),
            "forces": cfg.forces, "seconds": cfg.seconds, "envs": cfg.num_envs,
        })
    env.close()
    return pd.DataFrame(rows)


def plot_walk(table: pd.DataFrame, out: pathlib.Path) -> None:
    fig, (ax_v, ax_s) = subplots(1, 2, figsize=(10, 4))
    top = float(table["command_mps"].max())
    ax_v.plot([0, top], [0, top], "k--", lw=1, label="commanded")
    for name, rows in table.groupby("policy", sort=False):
        ax_v.plot(rows["command_mps"], rows["forward_speed_mps"], "o-", label=name)
        ax_s.plot(rows["command_mps"], 100 * rows["survival_rate"], "o-", label=name)
    ax_v.set_xlabel("commanded forward speed (m/s)")
    ax_v.set_ylabel("measured forward speed (m/s)")
    ax_s.set_xlabel("commanded forward speed (m/s)")
    ax_s.set_ylabel("episodes not ended (%)")
    ax_s.set_ylim(-5, 105)
    forces = "training force events on" if bool(table["forces"].iloc[0]) else "no force events"
    ax_v.set_title(f"walking, {table['seconds'].iloc[0]:g} s, {forces}", fontsize=9)
    ax_s.set_title("survival", fontsize=9)
    for ax in (ax_v, ax_s):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    save(fig, out)


def walk_experiment(policies: list[EvalPolicy], cfg: WalkConfig, out_dir: pathlib.Path) -> pd.DataFrame:
    out_dir.mkdir(parents=True, exist_ok=True)
    table = pd.concat([run_walk(p, cfg) for p in policies], ignore_index=True)
    table.to_csv(out_dir / "walk.csv", index=False)
    plot_walk(table, out_dir / "walk.png")
    return table
