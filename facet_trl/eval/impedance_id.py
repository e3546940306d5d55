"""Impedance identification: which (Kp, Kd, m) does a policy realise when it is commanded one?

The standing robot (position mode, zero offset) receives a horizontal force step of
``force`` N along its heading for ``push`` s, then none for ``release`` s. Along that
axis the commanded impedance is ``m ẍ + Kd ẋ + Kp (x − x0) = F``. Per env we report

* ``kp_static = F / Δx`` with Δx the mean displacement over the last second of the push
  (the most robust stiffness estimate), and
* a least-squares fit of (m, Kd, Kp) to the whole response (positions smoothed over
  ``smooth`` steps, derivatives by central differences).

No published system reports this; it tells users how faithfully a policy realises the
impedance they command.
"""

from __future__ import annotations

import dataclasses
import pathlib

import pandas as pd
import torch

from facet_trl.eval.figures import save, subplots
from facet_trl.eval.policies import EvalPolicy, rollout
from facet_trl.eval.scenes import failure_free
from facet_trl.transforms import ExternalForces, FixedCommand, ImpedanceCommand, ScriptedForce


def fit_impedance(x: torch.Tensor, force: torch.Tensor, dt: float, smooth: int = 5) -> torch.Tensor:
    """Least-squares (m, Kd, Kp) [N, 3] of ``m ẍ + Kd ẋ + Kp x = F`` for displacements ``x`` and forces [N, T]."""
    if smooth > 1:
        kernel = torch.ones(1, 1, smooth, dtype=x.dtype) / smooth
        x = torch.nn.functional.conv1d(x[:, None], kernel, padding=smooth // 2)[:, 0, : x.shape[1]]
    v = (x[:, 2:] - x[:, :-2]) / (2 * dt)
    a = (x[:, 2:] - 2 * x[:, 1:-1] + x[:, :-2]) / dt**2
    lo, hi = smooth, x.shape[1] - 2 - smooth  # drop the filter's edges
    design = torch.stack([a, v, x[:, 1:-1]], -1)[:, lo:hi]
    target = force[:, 1:-1][:, lo:hi, None]
    return torch.linalg.lstsq(design.double(), target.double()).solution[..., 0].to(x.dtype)


@dataclasses.dataclass
class ImpedanceIdConfig:
    kps: tuple[float, ...] = (8.0, 16.0, 24.0, 32.0)
    mass: float = 1.0
    force: float = 15.0
    settle: float = 1.0
    push: float = 3.0
    release: float = 3.0
    num_envs: int = 64
    seed: int = 0


def run_impedance_id(policy: EvalPolicy, cfg: ImpedanceIdConfig) -> pd.DataFrame:
    steps = policy.steps(cfg.settle + cfg.push + cfg.release)
    env = policy.make_env(cfg.num_envs, {"env": {"max_episode_steps": steps + 10}}, seed=cfg.seed)
    command = env.transform_of(ImpedanceCommand)
    forces = env.transform_of(ExternalForces)
    forces.set_script(ScriptedForce("constant", start=cfg.settle, duration=cfg.push, vector=(cfg.force, 0.0, 0.0)))
    dt, rows = env.base_env.dt, []
    ratio = command.cfg.damping_ratio
    for kp in cfg.kps:
        command.set_fixed(FixedCommand("position", kp=kp, mass=cfg.mass, offset=(0.0, 0.0)))
        env.set_seed(cfg.seed)
        out = rollout(policy, env, steps, f"impedance-id Kp {kp:g}")
        yaw = out["base_yaw"][:, 0, 0]
        axis = torch.stack([torch.cos(yaw), torch.sin(yaw)], -1)
        start = int(cfg.settle / dt)
        pos = (out["next", "base_pos_w"][..., :2] * axis[:, None]).sum(-1)
        x = pos - pos[:, start - 5 : start].mean(-1, keepdim=True)
        f = (out["next", "applied_ext_force"][..., :2] * axis[:, None]).sum(-1)
        end_push = int((cfg.settle + cfg.push) / dt)
        static = cfg.force / x[:, end_push - int(1.0 / dt) : end_push].mean(-1)
        fit = fit_impedance(x[:, start - 10 :], f[:, start - 10 :], dt)
        alive = failure_free(out)
        for i in torch.nonzero(alive).squeeze(-1).tolist():
            rows.append({"policy": policy.name, "kp_cmd": kp, "kd_cmd": ratio * kp**0.5, "mass_cmd": cfg.mass, "env": i,
                         "kp_static": float(static[i]), "mass_fit": float(fit[i, 0]), "kd_fit": float(fit[i, 1]),
                         "kp_fit": float(fit[i, 2])})
    env.close()
    return pd.DataFrame(rows)


def impedance_id_experiment(policies: list[EvalPolicy], cfg: ImpedanceIdConfig, out_dir: pathlib.Path) -> pd.DataFrame:
    out_dir.mkdir(parents=True, exist_ok=True)
    per_env = pd.concat([run_impedance_id(p, cfg) for p in policies if p.task == "facet"], ignore_index=True)
    per_env.to_csv(out_dir / "impedance_id_per_env.csv", index=False)
    summary = per_env.groupby(["policy", "kp_cmd"], sort=False).median(numeric_only=True).drop(columns="env").reset_index()
    summary["envs"] = per_env.groupby(["policy", "kp_cmd"], sort=False).size().to_numpy()
    summary.to_csv(out_dir / "impedance_id.csv", index=False)
    fig, axes = subplots(1, 3, figsize=(13, 4))
    for name, rows in summary.groupby("policy", sort=False):
        axes[0].plot(rows["kp_cmd"], rows["kp_static"], "o-", label=f"{name} (static)")
        axes[0].plot(rows["kp_cmd"], rows["kp_fit"], "s--", label=f"{name} (fit)")
        axes[1].plot(rows["kd_cmd"], rows["kd_fit"], "o-", label=name)
        axes[2].plot(rows["kp_cmd"], rows["mass_fit"], "o-", label=name)
    lims = [0, max(cfg.kps) * 1.1]
    axes[0].plot(lims, lims, "k:", lw=1)
    kd_max = 2.5 * max(cfg.kps) ** 0.5
    axes[1].plot([0, kd_max], [0, kd_max], "k:", lw=1)
    axes[2].axhline(cfg.mass, color="k", ls=":", lw=1)
    for ax, title in zip(axes, ("realised Kp vs commanded", "realised Kd vs commanded", "realised mass (commanded: dotted)")):
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_xlabel("commanded Kp (N/m)")
    axes[1].set_xlabel("commanded Kd (N·s/m)")
    axes[2].set_xlabel("commanded Kp (N/m)")
    save(fig, out_dir / "impedance_id.png")
    return summary
