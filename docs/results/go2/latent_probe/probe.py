"""What a student's estimate says about the push and the reference: a linear probe of the teacher's latent.

The teacher's encoder maps the privileged groups (priv, ext) to a 128-dim latent; a student's estimator
predicts that latent from its history. A ridge regression fitted on true latents reads back a few
privileged quantities from a latent: the push along the robot's heading (ext force x, N), the reference
model's velocity and offset along it (its first target, base frame) and the robot's own forward velocity.
It is fitted on the true latents of every given policy's rollouts pooled (20 % of the steps held out for
its R^2; with ``--fit-force-events`` also on 10 s of walking at 1.0 m/s under the training force events),
so adding a policy moves the others' readings a little. Applied to a policy's estimate it tells
what its estimator believes, against the truth and against the probe's reading of the true latent (which
checks the probe on that policy's states), in the steady part of three conditions (64 envs, seed 0):

* compliance: compliant mode (Kp 0) with Kd 8, a 10 N push from 1 s (the eval's compliance condition),
  steady window 3.5-6 s;
* impedance-id: position mode Kp 16, a 15 N push from 1 to 4 s, window 3-4 s;
* walk: fixed-velocity mode at 1.0 m/s, no force events, window 2-6 s.

``--push KD,N`` adds a compliance condition at damping KD with an N-newton push (same timing and window).

Usage: python docs/results/go2/latent_probe/probe.py [--fit-force-events] [--push KD,N ...] OUT_DIR LABEL=CHECKPOINT [LABEL=CHECKPOINT ...]
Writes OUT_DIR/probe.csv (one row per probed policy, condition and quantity) and logs the probe's held-out R^2.
"""

from __future__ import annotations

import argparse
import logging
import pathlib

import pandas as pd
import torch

from facet_trl.config import to_dict
from facet_trl.eval.policies import load_policy, rollout
from facet_trl.training.trainer import load_agent_from
from facet_trl.transforms import (
    ExternalForces,
    ExternalForcesConfig,
    FixedCommand,
    ImpedanceCommand,
    ObservationGroups,
    ScriptedForce,
)

log = logging.getLogger("latent_probe")
QUANTITIES = ("push_x_N", "ref_vel_x", "ref_offset_x", "robot_vel_x")
# (name, command, scripted push (start, duration, N) or None, seconds, steady window (s))
CONDITIONS = (
    ("compliance Kd 8, 10 N", lambda ratio: FixedCommand("compliant", kp=(8.0 / ratio) ** 2, mass=1.0),
     (1.0, 6.0, 10.0), 6.0, (3.5, 6.0)),
    ("impedance-id Kp 16, 15 N", lambda ratio: FixedCommand("position", kp=16.0, mass=1.0, offset=(0.0, 0.0)),
     (1.0, 3.0, 15.0), 7.0, (3.0, 4.0)),
    ("walk 1.0 m/s", lambda ratio: FixedCommand("velocity", kp=12.0, mass=2.0, velocity=(1.0, 0.0)),
     None, 6.0, (2.0, 6.0)),
)
FORCE_EVENTS = ("walk 1.0 m/s, force events", CONDITIONS[-1][1], "training", 10.0, (1.0, 10.0))


def compliance_condition(spec: str) -> tuple:
    """``KD,N`` -> a compliance condition like the first of CONDITIONS at that damping and push."""
    kd, force = (float(v) for v in spec.split(","))
    return (f"compliance Kd {kd:g}, {force:g} N", lambda ratio: FixedCommand("compliant", kp=(kd / ratio) ** 2, mass=1.0),
            (1.0, 6.0, force), 6.0, (3.5, 6.0))


def targets(td, ext_scale: float) -> torch.Tensor:
    """[..., 4] the probed quantities from the privileged groups (layout: observation_groups.py's default priv)."""
    priv, ext = td["priv"], td["ext"]
    k = (priv.shape[-1] - 25) // 8  # base_lin_vel 3, base_lin_acc 3, base_ang_vel 3, feet_contact 4, torque 12
    ref = priv[..., 25:]
    return torch.stack([ext[..., 0] * ext_scale, ref[..., 3 * k], ref[..., 0], priv[..., 0]], -1)


def collect(spec: str, conditions: tuple) -> list[dict]:
    label, _, path = spec.partition("=")
    policy = load_policy(path, label)
    runs = []
    for name, make_command, push, seconds, window in conditions:
        steps = policy.steps(seconds)
        overrides = {"env": {"max_episode_steps": steps + 10}}
        if push == "training":
            overrides["forces"] = {**to_dict(ExternalForcesConfig()), "curriculum_steps": 0}
        env = policy.make_env(64, overrides, seed=0)
        agent, _, _ = load_agent_from(path, env.observation_spec, env.action_spec)
        agent.policy.eval()
        policy.module = agent.policy
        command = env.transform_of(ImpedanceCommand)
        command.set_fixed(make_command(command.cfg.damping_ratio))
        if isinstance(push, tuple):
            start, duration, force = push
            env.transform_of(ExternalForces).set_script(ScriptedForce("constant", start=start, duration=duration,
                                                                      vector=(force, 0.0, 0.0)))
        env.set_seed(0)
        out = rollout(policy, env, steps, name)
        with torch.no_grad():
            true = agent.encoder(out.select("priv", "ext").clone())["priv_latent"]
        lo, hi = (round(t / policy.dt) for t in window)
        runs.append({"policy": label, "condition": name, "true": true, "estimate": out["priv_estimate"],
                     "quantities": targets(out, env.transform_of(ObservationGroups).cfg.ext_force_scale), "window": (lo, hi)})
        env.close()
    return runs


def fit_probe(runs: list[dict], ridge: float = 1e-2) -> tuple[torch.Tensor, torch.Tensor]:
    """Ridge weights [129, 4] from true latents to the quantities (bias last), and the held-out R^2 [4]."""
    x = torch.cat([r["true"].reshape(-1, r["true"].shape[-1]) for r in runs]).double()
    y = torch.cat([r["quantities"].reshape(-1, len(QUANTITIES)) for r in runs]).double()
    x = torch.cat([x, torch.ones_like(x[:, :1])], -1)
    order = torch.randperm(len(x), generator=torch.Generator().manual_seed(0))
    held, train = order[: len(x) // 5], order[len(x) // 5 :]
    gram = x[train].T @ x[train] + ridge * torch.eye(x.shape[1], dtype=x.dtype)
    weights = torch.linalg.solve(gram, x[train].T @ y[train])
    residual = y[held] - x[held] @ weights
    r2 = 1 - residual.pow(2).mean(0) / y[held].var(0)
    return weights, r2


def read(latent: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    x = latent.double()
    return torch.cat([x, torch.ones_like(x[..., :1])], -1) @ weights


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("out_dir")
    parser.add_argument("policies", nargs="+", help="LABEL=CHECKPOINT (a teacher or a student)")
    parser.add_argument("--fit-force-events", action="store_true",
                        help="fit the probe on 10 s of walking under the training force events too")
    parser.add_argument("--push", action="append", default=[], metavar="KD,N",
                        help="another compliance condition (Kp 0) at damping KD with a push of N newtons; repeatable")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    conditions = (*CONDITIONS, *map(compliance_condition, args.push))
    conditions = (*conditions, FORCE_EVENTS) if args.fit_force_events else conditions
    fit_runs = [run for spec in args.policies for run in collect(spec, conditions)]
    weights, r2 = fit_probe(fit_runs)
    runs = [run for run in fit_runs if run["condition"] != FORCE_EVENTS[0]]
    log.info("probe R^2 on held-out true latents: %s", dict(zip(QUANTITIES, r2.tolist(), strict=True)))
    rows = []
    for r in runs:
        lo, hi = r["window"]
        for i, q in enumerate(QUANTITIES):
            rows.append({"policy": r["policy"], "condition": r["condition"], "quantity": q,
                         "true": float(r["quantities"][:, lo:hi, i].mean()),
                         "probe_of_true_latent": float(read(r["true"][:, lo:hi], weights)[..., i].mean()),
                         "probe_of_estimate": float(read(r["estimate"][:, lo:hi], weights)[..., i].mean()),
                         "probe_r2": float(r2[i])})
    table = pd.DataFrame(rows)
    out = pathlib.Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "probe.csv", index=False)
    with pd.option_context("display.width", 200, "display.max_rows", 200):
        log.info("\n%s", table.round(3).to_string(index=False))


if __name__ == "__main__":
    main()
