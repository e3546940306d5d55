"""Impulse robustness (paper §5): walk at 1.5 m/s, a lateral triangular push at t = 2 s, sweep its peak.

Success means that the episode does not end and that no non-foot body touches the ground
from the push on to the end of the episode. The impulse is reported both as the measured
``∫|F| dt`` of the force the env applied (= ½·peak·duration for a triangle) and as
``peak × duration`` (the convention of some figures). FACET policies walk in
fixed-velocity mode (Kp 12, m 2, as the authors' impulse command); velocity policies get
the same forward velocity as their own command. ``survival_rate`` (the episode did not
end: no fall, no tilt, no body on the ground for more than 0.04 s) is reported beside it,
as the looser criterion of the authors' scripts. ``touched_BODY`` gives, per watched body,
the share of envs in which it touched the ground from the push on (which contacts make the
failures).
"""

from __future__ import annotations

import dataclasses
import pathlib

import pandas as pd
import torch

from facet_trl.eval.figures import save, subplots
from facet_trl.eval.policies import EvalPolicy, rollout
from facet_trl.eval.scenes import (
    bodies_touched,
    commanded,
    failure_free,
    first_episode,
    heading_frame_xy,
    impulse_integral,
    survived,
)
from facet_trl.transforms import ExternalForces, FixedCommand, ImpedanceCommand, ScriptedForce


@dataclasses.dataclass
class ImpulseConfig:
    peaks: tuple[float, ...] = (50.0, 100.0, 200.0, 300.0, 400.0, 500.0, 600.0)
    duration: float = 0.5
    start: float = 2.0
    seconds: float = 6.0
    velocity: float = 1.5
    kp: float = 12.0
    mass: float = 2.0
    trajectory_peak: float = 400.0
    num_envs: int = 64
    seed: int = 0


def run_impulse(policy: EvalPolicy, cfg: ImpulseConfig) -> tuple[pd.DataFrame, dict[float, torch.Tensor]]:
    """Rows per peak (success rate, impulses) and the CoM xy paths [N, T, 2] per peak."""
    steps = policy.steps(cfg.seconds)
    env = policy.make_env(cfg.num_envs, {"env": {"max_episode_steps": steps + 10}}, seed=cfg.seed)
    env.transform_of(ImpedanceCommand).set_fixed(
        FixedCommand("velocity", kp=cfg.kp, mass=cfg.mass, velocity=(cfg.velocity, 0.0)))
    forces = env.transform_of(ExternalForces)
    bodies = env.base_env.robot.contact_bodies
    rows, paths = [], {}
    for peak in cfg.peaks:
        forces.set_script(ScriptedForce("impulse", start=cfg.start, duration=cfg.duration, vector=(0.0, peak, 0.0)))
        env.set_seed(cfg.seed)
        out = rollout(policy, env, steps, f"impulse peak {peak:g} N")
        start = round(cfg.start / env.base_env.dt)
        ok = failure_free(out, start=start)
        rows.append({
            "policy": policy.name, "peak_N": peak, "duration_s": cfg.duration,
            "impulse_peak_x_duration_Ns": peak * cfg.duration, "impulse_nominal_Ns": 0.5 * peak * cfg.duration,
            "impulse_integral_Ns": float(impulse_integral(out, env.base_env.dt).mean()),
            "success_rate": float(ok.float().mean()), "survival_rate": float(survived(out).float().mean()),
            "envs": cfg.num_envs,
            "forward_velocity_before": float(commanded(out, env.base_env.dt, until=cfg.start).mean()),
            # which bodies make the failures: per watched body, the share of envs it touched the ground in
            **{f"touched_{name}": float(share) for name, share in zip(bodies, bodies_touched(out, start))},
        })
        xy = heading_frame_xy(out)
        paths[peak] = torch.where(first_episode(out)[..., None], xy, torch.nan)  # later episodes start elsewhere
    env.close()
    return pd.DataFrame(rows), paths


def plot_impulse(table: pd.DataFrame, paths: dict[str, torch.Tensor], out: pathlib.Path, trajectory_peak: float) -> None:
    fig, axes = subplots(1, 1 + len(paths), figsize=(5 + 4 * len(paths), 4), squeeze=False)
    ax = axes[0, 0]
    for name, rows in table.groupby("policy", sort=False):
        ax.plot(rows["impulse_nominal_Ns"], 100 * rows["success_rate"], "o-", label=name)
    ax.set_xlabel("impulse ∫F dt = ½ peak × duration (N·s)")
    ax.set_ylabel("success (%)")
    ax.set_ylim(-5, 105)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("lateral impulse at 1.5 m/s")
    for ax, (name, xy) in zip(axes[0, 1:], paths.items()):
        for path in xy:
            ax.plot(path[:, 0], path[:, 1], lw=0.7, alpha=0.6)
        ax.set_title(f"{name}: CoM paths, {trajectory_peak:.0f} N peak", fontsize=9)
        ax.set_xlabel("forward (m)")
        ax.set_ylabel("left (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    save(fig, out)


def impulse_experiment(policies: list[EvalPolicy], cfg: ImpulseConfig, out_dir: pathlib.Path) -> pd.DataFrame:
    out_dir.mkdir(parents=True, exist_ok=True)
    tables, paths = [], {}
    for policy in policies:
        table, per_peak = run_impulse(policy, cfg)
        tables.append(table)
        nearest = min(per_peak, key=lambda p: abs(p - cfg.trajectory_peak))
        paths[policy.name] = per_peak[nearest]
    table = pd.concat(tables, ignore_index=True)
    table.to_csv(out_dir / "impulse.csv", index=False)
    plot_impulse(table, paths, out_dir / "impulse.png", cfg.trajectory_peak)
    return table
