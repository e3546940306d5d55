"""The ablation study's tracking metrics (paper appendix "Ablation Study") on any policy.

Under the training distribution of commands and random forces, a measurement-only
reference model beside the policy's own one integrates the commanded impedance from
start times t − 8Δt, t − 16Δt, t − 32Δt and from the episode start (open loop), and a
second one restarts every step (closed loop, whose acceleration is the acceleration
target). Per policy: mean planar position and velocity errors against each target and the
acceleration error against the closed-loop target, over each env's steps until it falls
(the episode's end; a non-foot contact does not stop the tracking, as in training), and
the success rate (the paper's: no fall and no non-foot body touching the ground over the
episode), the survival rate (no fall) and the mean time until the fall: the errors of a
policy that falls early cover a shorter, easier window (the open-loop target drifts with
time), so read them together.

The paper's three numbers (appendix, "Ablation Study") are ``pos_err`` = Σ_t' ‖p_ref^t' − p‖²
and ``vel_err`` likewise over the four start times, and ``acc_err`` = ‖a_ref − a‖² against the
closed-loop target, each averaged over the steps; the per-start-time mean distances are
given beside them. The table is also given normalised to a reference policy (1.0 = as
good as it; lower errors are better), as the paper's table is, and plotted.
"""

from __future__ import annotations

import dataclasses
import pathlib

import pandas as pd
import torch

from facet_trl.config import to_dict
from facet_trl.eval.figures import save, subplots
from facet_trl.eval.policies import EvalPolicy, rollout
from facet_trl.eval.scenes import failure_free
from facet_trl.transforms import ImpedanceReference

OFFSETS = (8, 16, 32, 0)
PAPER_METRICS = ("pos_err", "vel_err", "acc_err")


@dataclasses.dataclass
class AblationConfig:
    seconds: float = 20.0
    num_envs: int = 64
    seed: int = 0


def tracking_errors(out, alive: torch.Tensor) -> dict[str, float]:
    """Mean errors over the steps where ``alive`` [N, T] holds."""
    nxt = out["next"]
    pos, vel = nxt["impedance", "pos"][..., :2], nxt["impedance", "vel"][..., :2]  # [N, T, B, 2]
    w = alive.float()

    def mean(x: torch.Tensor) -> float:  # x [N, T, B] or [N, T]: over alive steps (and bodies)
        x = x.mean(-1) if x.dim() == 3 else x
        return float((x * w).sum() / w.sum())

    res = {"pos_err": 0.0, "vel_err": 0.0}
    for k, d in enumerate(OFFSETS):
        name = "open" if d == 0 else f"{d}dt"
        e_pos = torch.linalg.vector_norm(nxt["metrics", "ref_pos"][..., k, :, :2] - pos, dim=-1)
        e_vel = torch.linalg.vector_norm(nxt["metrics", "ref_vel"][..., k, :, :2] - vel, dim=-1)
        res["pos_err"] += mean(e_pos.square())
        res["vel_err"] += mean(e_vel.square())
        res[f"pos_dist_{name}"] = mean(e_pos)
        res[f"vel_dist_{name}"] = mean(e_vel)
    acc = nxt["base_lin_acc_w"][..., :2]
    e_acc = torch.linalg.vector_norm(nxt["closed", "ref_acc"][..., 0, :2] - acc, dim=-1)
    res["acc_err"] = mean(e_acc.square())
    res["acc_dist_closed"] = mean(e_acc)
    return res


def run_ablation(policy: EvalPolicy, cfg: AblationConfig) -> dict[str, float]:
    steps = policy.steps(cfg.seconds)
    forces = {**to_dict(policy.env_cfg.forces), "curriculum_steps": 0}  # the full training force distribution
    env = policy.make_env(cfg.num_envs, {"env": {"max_episode_steps": steps + 10}, "forces": forces}, seed=cfg.seed)
    dt = env.base_env.dt
    env.append_transform(ImpedanceReference(OFFSETS, dt=dt, out_prefix="metrics"))
    env.append_transform(ImpedanceReference((1,), dt=dt, out_prefix="closed"))
    out = rollout(policy, env, steps, "ablation")
    env.close()
    nxt = out["next"]
    alive = ~(nxt["terminated"].squeeze(-1).cumsum(-1) > 0)  # up to (not including) the fall
    errors = tracking_errors(out, alive)
    head = {k: errors.pop(k) for k in PAPER_METRICS}
    return {"policy": policy.name, **head, "success_rate": float(failure_free(out).float().mean()),
            "survival_rate": float(alive[:, -1].float().mean()), "mean_seconds_up": float(alive.float().sum(-1).mean() * dt),
            **errors}


def markdown(table: pd.DataFrame, digits: int = 3) -> str:
    cols = list(table.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, row in table.iterrows():
        cells = [f"{v:.{digits}g}" if isinstance(v, float) else str(v) for v in row]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_ablation(normalised: pd.DataFrame, rates: pd.DataFrame, ref_name: str, out: pathlib.Path) -> None:
    """The paper's table as bars: normalised errors (log scale) and the success and survival rates."""
    fig, (ax_err, ax_ok) = subplots(1, 2, figsize=(4 + 1.2 * len(normalised), 4), width_ratios=(3, 1))
    names = list(normalised["policy"])
    width = 0.8 / len(PAPER_METRICS)
    for j, metric in enumerate(PAPER_METRICS):
        xs = [i + (j - (len(PAPER_METRICS) - 1) / 2) * width for i in range(len(names))]
        ax_err.bar(xs, normalised[metric], width, label=metric.removesuffix("_err"))
    ax_err.set_yscale("log")
    ax_err.axhline(1.0, color="k", lw=0.8)
    ax_err.set_xticks(range(len(names)), names, rotation=20, fontsize=8)
    ax_err.set_ylabel(f"error / {ref_name}'s (lower is better)")
    ax_err.legend(fontsize=8)
    ax_err.grid(alpha=0.3, axis="y")
    for j, (column, color) in enumerate(zip(rates.columns, ("tab:gray", "tab:purple"))):
        ax_ok.bar([i + (j - 0.5) * 0.4 for i in range(len(names))], rates[column], 0.4, color=color,
                  label=column.removesuffix("_rate"))
    ax_ok.set_xticks(range(len(names)), names, rotation=60, fontsize=7)
    ax_ok.set_ylim(0, 1)
    ax_ok.set_ylabel("fraction of envs over the episode")
    ax_ok.legend(fontsize=8)
    save(fig, out)


def ablation_experiment(policies: list[EvalPolicy], cfg: AblationConfig, out_dir: pathlib.Path,
                        reference: str | None = None) -> pd.DataFrame:
    out_dir.mkdir(parents=True, exist_ok=True)
    table = pd.DataFrame([run_ablation(p, cfg) for p in policies])
    ref_name = reference or table["policy"].iloc[0]
    if ref_name not in set(table["policy"]):
        raise ValueError(f"reference policy {ref_name!r} is not among {list(table['policy'])}")
    ref = table[table["policy"] == ref_name].iloc[0]
    normalised = table.copy()  # errors only: the rates and times stay as measured
    for col in [c for c in table.columns if c.endswith("_err") or "_dist_" in c]:
        normalised[col] = table[col] / ref[col] if ref[col] else float("nan")
    table.to_csv(out_dir / "ablation.csv", index=False)
    normalised.to_csv(out_dir / "ablation_normalised.csv", index=False)
    shown = ["policy", *PAPER_METRICS, "success_rate", "survival_rate", "mean_seconds_up"]
    (out_dir / "ablation.md").write_text(
        f"## Normalised to {ref_name} (the paper's errors; success and survival as fractions, mean seconds until the fall)\n\n"
        + markdown(normalised[shown])
        + "\n## Tracking metrics (m², m²/s², m²/s⁴; *_dist: mean distances in m, m/s, m/s²)\n\n" + markdown(table))
    plot_ablation(normalised, normalised[["success_rate", "survival_rate"]], ref_name, out_dir / "ablation.png")
    return table
