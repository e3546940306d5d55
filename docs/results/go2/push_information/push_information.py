"""Does the shipped student's estimator input hold a steady Kp = 0 push better than its estimate reads it (rule.txt)?

Rollouts of one student (64 envs, seed 0) in compliant mode (Kp 0) at Kd 6 / 8 / 11 under a constant push along the
heading of 0 / 2.5 / 5 / 7.5 / 10 / 15 N from 1 s; per env, means over the steady window 3.5-6 s of (i) the estimate
(``priv_estimate``), (ii) the estimator's inputs as it reads them, noise included (its ``history_keys``), (iii) both;
and, as a control outside the rule, (iv) ``speed``: the robot's true forward speed v, v * Kd and Kd only (under a steady
Kp = 0 push a policy's speed grows with the push, so the push can be read back from how the policy yielded to it).
Ridge readouts of the push (N, the ext force along the base x axis), fitted on the 0 / 2.5 / 7.5 / 15 N runs and
applied to the 5 and 10 N ones.

Usage: python docs/results/go2/push_information/push_information.py OUT_DIR [CHECKPOINT]
Writes OUT_DIR/readings.csv (per readout and held-out condition) and OUT_DIR/readings.png.
"""

from __future__ import annotations

import argparse
import logging
import pathlib

import matplotlib.pyplot as plt
import pandas as pd
import torch

from facet_trl.config import from_dict
from facet_trl.eval.policies import load_policy, rollout
from facet_trl.training import Recipe, load_checkpoint
from facet_trl.transforms import ExternalForces, FixedCommand, ImpedanceCommand, ObservationGroups, ScriptedForce

log = logging.getLogger("push_information")
KDS = (6.0, 8.0, 11.0)
PUSHES = (0.0, 2.5, 5.0, 7.5, 10.0, 15.0)
HELD_OUT = (5.0, 10.0)
SECONDS, WINDOW = 6.0, (3.5, 6.0)
RIDGES = (1e-2, 1e-1, 1.0, 10.0, 100.0, 1000.0)


def collect(path: str) -> list[dict]:
    """One record per (Kd, push): window means of the estimate and of the estimator's inputs, and the push read."""
    policy = load_policy(path, "student")
    history_keys = from_dict(Recipe, load_checkpoint(path)["recipe"]).model.estimator.history_keys
    records = []
    for kd in KDS:
        for push in PUSHES:
            steps = policy.steps(SECONDS)
            env = policy.make_env(64, {"env": {"max_episode_steps": steps + 10}}, seed=0)
            command = env.transform_of(ImpedanceCommand)
            command.set_fixed(FixedCommand("compliant", kp=(kd / command.cfg.damping_ratio) ** 2, mass=1.0))
            env.transform_of(ExternalForces).set_script(ScriptedForce("constant", start=1.0, duration=SECONDS,
                                                                      vector=(push, 0.0, 0.0)))
            env.set_seed(0)
            out = rollout(policy, env, steps, f"Kd {kd:g}, {push:g} N")
            lo, hi = (round(t / policy.dt) for t in WINDOW)
            window = out[:, lo:hi]
            inputs = torch.cat([window[k].flatten(2) for k in history_keys], -1)
            scale = env.transform_of(ObservationGroups).cfg.ext_force_scale
            speed = window["priv"][..., 0].mean(1, keepdim=True)  # the base's forward velocity (priv's first term)
            records.append({"kd": kd, "push": push, "estimate": window["priv_estimate"].mean(1),
                            "speed": torch.cat([speed, speed * kd, torch.full_like(speed, kd)], -1),
                            "inputs": inputs.mean(1), "read": (window["ext"][..., 0] * scale).mean(1)})
            env.close()
    return records


def ridge_fit(x: torch.Tensor, y: torch.Tensor, ridge: float) -> tuple[torch.Tensor, ...]:
    mean, std = x.mean(0), x.std(0).clamp_min(1e-6)
    z = (x - mean) / std
    z = torch.cat([z, torch.ones_like(z[:, :1])], -1)
    eye = torch.eye(z.shape[1], dtype=z.dtype)
    eye[-1, -1] = 0.0  # the bias is not shrunk
    weights = torch.linalg.solve(z.T @ z + ridge * eye, z.T @ y)
    return mean, std, weights


def ridge_apply(model: tuple[torch.Tensor, ...], x: torch.Tensor) -> torch.Tensor:
    mean, std, weights = model
    z = (x - mean) / std
    return torch.cat([z, torch.ones_like(z[:, :1])], -1) @ weights


def readout(records: list[dict], features) -> tuple[tuple[torch.Tensor, ...], float]:
    """Ridge readout of the push from ``features(record)``, fitted on the non-held-out push levels; its strength is
    the one that scores best on envs 32-63 when fitted on envs 0-31."""
    fit = [r for r in records if r["push"] not in HELD_OUT]
    x = torch.cat([features(r) for r in fit]).double()
    y = torch.cat([r["read"] for r in fit]).double()
    half = torch.cat([torch.arange(len(r["read"])) < len(r["read"]) // 2 for r in fit])
    scores = {lam: (ridge_apply(ridge_fit(x[half], y[half], lam), x[~half]) - y[~half]).pow(2).mean().item()
              for lam in RIDGES}
    best = min(scores, key=scores.get)
    return ridge_fit(x, y, best), best


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("out_dir")
    parser.add_argument("checkpoint", nargs="?", default="checkpoints/go2/facet_student.pt")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    records = collect(args.checkpoint)
    features = {"estimate": lambda r: r["estimate"], "inputs": lambda r: r["inputs"],
                "both": lambda r: torch.cat([r["estimate"], r["inputs"]], -1),
                "speed": lambda r: r["speed"]}
    rows = []
    for name, feature in features.items():
        model, lam = readout(records, feature)
        for r in records:
            reading = ridge_apply(model, feature(r).double())
            rows.append({"readout": name, "ridge": lam, "kd": r["kd"], "push_N": r["push"],
                         "held_out": r["push"] in HELD_OUT, "true_N": float(r["read"].mean()),
                         "reading_N": float(reading.mean()), "reading_std_N": float(reading.std())})
    table = pd.DataFrame(rows)
    table["bias_N"] = table.reading_N - table.true_N
    out = pathlib.Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "readings.csv", index=False)
    held = table[table.held_out]
    summary = held.groupby("readout", sort=False).bias_N.apply(lambda b: b.abs().mean()).rename("mean_abs_bias_N")
    with pd.option_context("display.width", 200, "display.max_rows", 200):
        log.info("held-out push levels:\n%s", held.round(3).to_string(index=False))
        log.info("mean absolute bias over the held-out conditions:\n%s", summary.round(3).to_string())

    fig, axes = plt.subplots(1, len(KDS), figsize=(4.2 * len(KDS), 3.6), sharey=True)
    for ax, kd in zip(axes, KDS, strict=True):
        for name, style in zip(features, ("o-", "s--", "^:", "x-."), strict=True):
            part = table[(table.readout == name) & (table.kd == kd)]
            ax.errorbar(part.true_N, part.reading_N, yerr=part.reading_std_N, fmt=style, capsize=2, label=name)
        ax.plot([0, max(PUSHES)], [0, max(PUSHES)], color="grey", lw=0.8)
        for level in HELD_OUT:
            ax.axvline(level, color="grey", lw=0.5, ls=":")
        ax.set_title(f"Kd {kd:g} (held out: {', '.join(f'{p:g}' for p in HELD_OUT)} N)")
        ax.set_xlabel("push applied (N)")
    axes[0].set_ylabel("push read (N), mean ± sd over envs")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(out / "readings.png", dpi=120)


if __name__ == "__main__":
    main()
