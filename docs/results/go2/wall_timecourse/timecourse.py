"""What a student's estimate holds while it meets the wall: the time course around the first contact.

The wall experiment's condition (wall 2 m ahead, 700 N/m, 4 N·s/m, fixed-velocity mode at ``--velocity``),
64 envs, for each given student at each ``--kp``. At every control step from 0.2 s before each env's first
contact to 0.5 s after it (the impulse's window), averaged over the envs that touched:

* ``wall_N``: the wall's force magnitude; ``push_true_N``: the ext group's force along the base's x (what the
  teacher's encoder reads);
* ``push_probe_true_N`` / ``push_probe_est_N``: that push read by a ridge probe from the true latent (the teacher's
  encoder on the privileged groups) and from the student's estimate; the probe is fitted on the true latents of
  every rollout here (20 % of the steps held out for its R^2);
* ``action_gap``: the norm of the student actor's mean action on its estimate minus on the true latent (the
  part of its action the estimate changes);
* ``speed_mps``: the base's velocity along the wall's normal.

Usage: python docs/results/go2/wall_timecourse/timecourse.py OUT_DIR LABEL=STUDENT.pt [...] [--kp 8 --kp 32] [--seed 2]
Writes OUT_DIR/timecourse.csv, OUT_DIR/summary.csv (:func:`summary`) and OUT_DIR/timecourse.png.
"""

from __future__ import annotations

import argparse
import logging
import pathlib

import pandas as pd
import torch

from facet_trl.eval.figures import save, subplots
from facet_trl.eval.policies import load_policy, rollout
from facet_trl.eval.wall import WallConfig, add_wall
from facet_trl.modules.actor_critic import actor_mean, mean_action_on
from facet_trl.training.trainer import load_agent_from
from facet_trl.transforms import FixedCommand, ImpedanceCommand, ObservationGroups

log = logging.getLogger("wall_timecourse")
BEFORE, AFTER = 0.2, 0.5


def run(spec: str, kp: float, velocity: float, seed: int) -> dict:
    label, _, path = spec.partition("=")
    policy = load_policy(path, label)
    cfg = WallConfig(seed=seed)
    steps = policy.steps(cfg.seconds)
    env = policy.make_env(cfg.num_envs, {"env": {"max_episode_steps": steps + 10}}, seed=seed)
    add_wall(env, cfg)
    agent, _, _ = load_agent_from(path, env.observation_spec, env.action_spec)
    if agent.estimator is None:
        raise SystemExit(f"{path}: not a student (it has no estimator)")
    agent.policy.eval()
    policy.module = agent.policy
    env.transform_of(ImpedanceCommand).set_fixed(FixedCommand("velocity", kp=kp, mass=cfg.mass, velocity=(velocity, 0.0)))
    env.set_seed(seed)
    out = rollout(policy, env, steps, f"wall {velocity:g} m/s Kp {kp:g}")
    scale = env.transform_of(ObservationGroups).cfg.ext_force_scale
    with torch.no_grad():
        true = agent.encoder(out.select("priv", "ext").clone())["priv_latent"]
        mean = actor_mean(agent.actor)
        on_est = mean.module(*[out.get(k) for k in mean.in_keys])
        on_true = mean_action_on(mean.module, mean.in_keys, out, "priv_estimate", true)
    force = out["next", "wall", "force"]
    normal = out["wall", "normal"][:, 0]
    env.close()
    return {"policy": label, "kp": kp, "dt": policy.dt, "true": true, "estimate": out["priv_estimate"],
            "push": out["ext"][..., 0] * scale, "wall": torch.linalg.vector_norm(force, dim=-1),
            "gap": torch.linalg.vector_norm(on_est - on_true, dim=-1),
            "speed": (out["next", "base_lin_vel_w"][..., :2] * normal[:, None]).sum(-1)}


def fit_probe(runs: list[dict], ridge: float = 1e-2) -> tuple[torch.Tensor, float]:
    """Ridge weights [129] from true latents to the push (bias last) and its held-out R^2."""
    x = torch.cat([r["true"].reshape(-1, r["true"].shape[-1]) for r in runs]).double()
    y = torch.cat([r["push"].reshape(-1) for r in runs]).double()
    x = torch.cat([x, torch.ones_like(x[:, :1])], -1)
    order = torch.randperm(len(x), generator=torch.Generator().manual_seed(0))
    held, train = order[: len(x) // 5], order[len(x) // 5 :]
    weights = torch.linalg.solve(x[train].T @ x[train] + ridge * torch.eye(x.shape[1], dtype=x.dtype), x[train].T @ y[train])
    residual = y[held] - x[held] @ weights
    return weights, float(1 - residual.pow(2).mean() / y[held].var())


def read(latent: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    x = latent.double()
    return torch.cat([x, torch.ones_like(x[..., :1])], -1) @ weights


def aligned(r: dict, weights: torch.Tensor) -> pd.DataFrame:
    """Rows per step offset from the first contact: each quantity's mean over the envs that touched."""
    touched = r["wall"] > 0
    hit = touched.any(-1)
    first = touched.float().argmax(-1)
    series = {"wall_N": r["wall"], "push_true_N": r["push"], "push_probe_true_N": read(r["true"], weights).float(),
              "push_probe_est_N": read(r["estimate"], weights).float(), "action_gap": r["gap"], "speed_mps": r["speed"]}
    lo, hi = -round(BEFORE / r["dt"]), round(AFTER / r["dt"])
    rows = []
    for k in range(lo, hi):
        t = first + k
        ok = hit & (t >= 0) & (t < r["wall"].shape[1])
        idx = t.clamp(0, r["wall"].shape[1] - 1)
        row = {"policy": r["policy"], "kp": r["kp"], "step": k, "time_s": k * r["dt"], "envs": int(ok.sum())}
        for name, value in series.items():
            row[name] = float(value.gather(1, idx[:, None])[ok].mean())
        rows.append(row)
    return pd.DataFrame(rows)


def summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per policy and Kp (rule.txt's answer): t50, the first time from the contact that a probe reading holds half
    of the true push's most negative value (true latent / estimate) and their lag; the estimate's most negative
    reading over the true latent's; the estimate's mean reading before the contact."""
    rows = []
    for (policy, kp), g in table.groupby(["policy", "kp"], sort=False):
        half, after = g["push_true_N"].min() / 2, g[g["time_s"] >= 0]
        t50 = {c: float(after["time_s"][after[c] <= half].min()) for c in ("push_probe_true_N", "push_probe_est_N")}
        rows.append({"policy": policy, "kp": kp, "t50_true_s": t50["push_probe_true_N"], "t50_est_s": t50["push_probe_est_N"],
                     "lag_s": t50["push_probe_est_N"] - t50["push_probe_true_N"],
                     "peak_ratio": g["push_probe_est_N"].min() / g["push_probe_true_N"].min(),
                     "before_contact_est_N": g["push_probe_est_N"][g["time_s"] < 0].mean()})
    return pd.DataFrame(rows)


def plot(table: pd.DataFrame, out: pathlib.Path) -> None:
    groups = list(table.groupby(["policy", "kp"], sort=False))
    fig, axes = subplots(2, len(groups), figsize=(4.5 * len(groups), 6.5), squeeze=False)
    for col, ((policy, kp), g) in enumerate(groups):
        ax = axes[0][col]
        for name, style in (("push_true_N", "k-"), ("push_probe_true_N", "b--"), ("push_probe_est_N", "r-")):
            ax.plot(g["time_s"], g[name], style, label=name)
        ax.set_title(f"{policy}, Kp {kp:g}")
        ax.set_ylabel("push along the base's x (N)")
        ax.legend(fontsize=7)
        ax = axes[1][col]
        ax.plot(g["time_s"], g["action_gap"], "r-", label="|a(estimate) - a(true latent)|")
        ax.plot(g["time_s"], g["speed_mps"], "k-", label="speed along the normal (m/s)")
        ax.set_xlabel("time from first contact (s)")
        ax.legend(fontsize=7)
    save(fig, out)


def write(runs: list[dict], weights: torch.Tensor, r2: float, out: pathlib.Path, name: str, summary_name: str) -> None:
    """OUT/NAME.csv (the aligned curves of every run), OUT/NAME.png and OUT/SUMMARY_NAME.csv (:func:`summary`)."""
    table = pd.concat([aligned(r, weights) for r in runs], ignore_index=True).assign(probe_r2=r2)
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / f"{name}.csv", index=False)
    plot(table, out / f"{name}.png")
    summary(table).to_csv(out / f"{summary_name}.csv", index=False)
    with pd.option_context("display.width", 200, "display.max_rows", 400):
        log.info("\n%s\n%s", table.round(3).to_string(index=False), summary(table).round(3).to_string(index=False))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("out_dir")
    parser.add_argument("policies", nargs="+", help="LABEL=STUDENT_CHECKPOINT")
    parser.add_argument("--kp", type=float, action="append", help="Kp (repeatable; default 8 and 32)")
    parser.add_argument("--velocity", type=float, default=1.5)
    parser.add_argument("--seed", type=int, default=2)
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    runs = [run(spec, kp, args.velocity, args.seed) for spec in args.policies for kp in args.kp or (8.0, 32.0)]
    weights, r2 = fit_probe(runs)
    log.info("push probe R^2 on held-out true latents: %.3f", r2)
    write(runs, weights, r2, pathlib.Path(args.out_dir), "timecourse", "summary")


if __name__ == "__main__":
    main()
