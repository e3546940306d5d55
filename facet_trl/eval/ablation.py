"""The ablation study's tracking metrics (paper appendix "Ablation Study") on any policy.

Under the training distribution of commands and random forces, a measurement-only
reference model beside the policy's own one integrates the commanded impedance from
start times t − 8Δt, t − 16Δt, t − 32Δt and from the episode start (open loop), and a
second one restarts every step (closed loop, whose acceleration is the acceleration
target). Per policy: mean planar position and velocity errors against each target, the
acceleration error against the closed-loop target (while the robot is up), and the
success rate (no fall, no non-foot ground contact over the episode). The table is also
given normalised to a reference policy (1.0 = as good as it; lower errors are better).
"""

from __future__ import annotations

import dataclasses
import pathlib

import pandas as pd
import torch

from facet_trl.config import to_dict
from facet_trl.eval.policies import EvalPolicy, rollout
from facet_trl.eval.scenes import failure_free
from facet_trl.transforms import ImpedanceReference

OFFSETS = (8, 16, 32, 0)


@dataclasses.dataclass
class AblationConfig:
    seconds: float = 20.0
    num_envs: int = 64
    seed: int = 0


def tracking_errors(out, alive: torch.Tensor) -> dict[str, float]:
    """Mean errors over the steps where the robot is still up; ``alive`` [N, T]."""
    nxt = out["next"]
    pos, vel = nxt["impedance", "pos"][..., :2], nxt["impedance", "vel"][..., :2]  # [N, T, B, 2]
    w = alive[..., None].float()
    res = {}
    for k, d in enumerate(OFFSETS):
        name = "open" if d == 0 else f"{d}dt"
        e_pos = torch.linalg.vector_norm(nxt["metrics", "ref_pos"][..., k, :, :2] - pos, dim=-1)
        e_vel = torch.linalg.vector_norm(nxt["metrics", "ref_vel"][..., k, :, :2] - vel, dim=-1)
        res[f"pos_err_{name}"] = float((e_pos * w).sum() / w.sum() / e_pos.shape[-1])
        res[f"vel_err_{name}"] = float((e_vel * w).sum() / w.sum() / e_vel.shape[-1])
    acc = nxt["base_lin_acc_w"][..., :2]
    e_acc = torch.linalg.vector_norm(nxt["closed", "ref_acc"][..., 0, :2] - acc, dim=-1)
    res["acc_err_closed"] = float((e_acc * alive.float()).sum() / alive.float().sum())
    return res


def run_ablation(policy: EvalPolicy, cfg: AblationConfig) -> dict[str, float]:
    steps = int(round(cfg.seconds / 0.02))
    forces = {**to_dict(policy.env_cfg.forces), "curriculum_steps": 0}  # the full training force distribution
    env = policy.make_env(cfg.num_envs, {"env": {"max_episode_steps": steps + 10}, "forces": forces}, seed=cfg.seed)
    dt = env.base_env.dt
    env.append_transform(ImpedanceReference(OFFSETS, dt=dt, out_prefix="metrics"))
    env.append_transform(ImpedanceReference((1,), dt=dt, out_prefix="closed"))
    out = rollout(policy, env, steps)
    env.close()
    nxt = out["next"]
    bad = nxt["undesired_contact"].any(-1) | nxt["terminated"].squeeze(-1)
    alive = ~(bad.cumsum(-1) > 0)
    row = {"policy": policy.name, **tracking_errors(out, alive), "success_rate": float(failure_free(out).float().mean())}
    return row


def markdown(table: pd.DataFrame, digits: int = 3) -> str:
    cols = list(table.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, row in table.iterrows():
        cells = [f"{v:.{digits}g}" if isinstance(v, float) else str(v) for v in row]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def ablation_experiment(policies: list[EvalPolicy], cfg: AblationConfig, out_dir: pathlib.Path,
                        reference: str | None = None) -> pd.DataFrame:
    out_dir.mkdir(parents=True, exist_ok=True)
    table = pd.DataFrame([run_ablation(p, cfg) for p in policies])
    ref_name = reference or table["policy"].iloc[0]
    if ref_name not in set(table["policy"]):
        raise ValueError(f"reference policy {ref_name!r} is not among {list(table['policy'])}")
    ref = table[table["policy"] == ref_name].iloc[0]
    normalised = table.copy()
    for col in table.columns[1:]:
        normalised[col] = table[col] / ref[col] if ref[col] else float("nan")
    table.to_csv(out_dir / "ablation.csv", index=False)
    normalised.to_csv(out_dir / "ablation_normalised.csv", index=False)
    (out_dir / "ablation.md").write_text(
        "## Tracking metrics (m, m/s, m/s²; success as a fraction)\n\n" + markdown(table)
        + f"\n## Normalised to {ref_name}\n\n" + markdown(normalised))
    return table
