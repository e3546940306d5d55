"""Can the student's estimator read the wall sooner from its inputs? An offline upper bound.

The shipped student walks into the wall experiment's wall (closed loop, its own estimate) at the commanded
``VELOCITIES`` x ``KPS`` on the training seeds, and under the training force events at 1.0 m/s; a copy of
its estimator is then fine-tuned on those recorded inputs (whole 5 s sequences from the reset, the recipe's
loss: the latent's MSE plus ``--action-weight`` x the actor's squared action error, masked at the reset) for
``--epochs`` passes. On a held-out seed's wall rollouts (the same inputs) the original and the fine-tuned
estimates are read with timecourse.py's push probe (fitted on the true latents of the held-out rollouts) from
0.2 s before the first contact to 0.5 s after it. Open loop: the fine-tuned estimate does not act.

Usage: python docs/results/go2/wall_timecourse/offline.py OUT_DIR STUDENT.pt [--epochs 20] [--lr 1e-4] [--save OUT.pt]
Writes OUT_DIR/offline.csv (timecourse.py's columns, policy = original / fine-tuned), OUT_DIR/offline_summary.csv
(timecourse.py's summary) and OUT_DIR/offline.png.
"""

from __future__ import annotations

import argparse
import copy
import logging
import pathlib
import sys

import pandas as pd
import torch
from tensordict import TensorDict
from torchrl.modules import set_recurrent_mode

from facet_trl.config import to_dict
from facet_trl.eval.policies import load_policy, rollout
from facet_trl.eval.wall import WallConfig, add_wall
from facet_trl.modules.actor_critic import actor_mean, mean_action_on
from facet_trl.training.checkpoint import load_checkpoint, save_checkpoint
from facet_trl.training.losses import masked_mse
from facet_trl.training.trainer import load_agent_from
from facet_trl.transforms import ExternalForcesConfig, FixedCommand, ImpedanceCommand, ObservationGroups

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from timecourse import aligned, fit_probe, plot, summary

log = logging.getLogger("wall_offline")
VELOCITIES, KPS = (1.0, 1.25, 1.5, 1.75), (8.0, 16.0, 24.0, 32.0)
TRAIN_SEEDS, HELD_OUT = (10, 11), 2


def record(path: str, seed: int, velocity: float, kp: float, wall: bool) -> TensorDict:
    policy = load_policy(path, "student")
    cfg = WallConfig(seed=seed)
    steps = policy.steps(cfg.seconds)
    overrides = {"env": {"max_episode_steps": steps + 10}}
    if not wall:
        overrides["forces"] = {**to_dict(ExternalForcesConfig()), "curriculum_steps": 0}
    env = policy.make_env(cfg.num_envs, overrides, seed=seed)
    if wall:
        add_wall(env, cfg)
    agent, _, _ = load_agent_from(path, env.observation_spec, env.action_spec)
    agent.policy.eval()
    policy.module = agent.policy
    env.transform_of(ImpedanceCommand).set_fixed(FixedCommand("velocity", kp=kp, mass=cfg.mass, velocity=(velocity, 0.0)))
    env.set_seed(seed)
    out = rollout(policy, env, steps, f"seed {seed} {'wall' if wall else 'force events'} {velocity:g} m/s Kp {kp:g}")
    scale = env.transform_of(ObservationGroups).cfg.ext_force_scale
    keys = {*agent.estimator.in_keys, *actor_mean(agent.actor).in_keys} - {"priv_estimate"}
    with torch.no_grad():
        true = agent.encoder(out.select("priv", "ext").clone())["priv_latent"]
    td = out.select(*keys).clone()
    td["estimator_hx"] = torch.zeros_like(td["estimator_hx"])
    td.update({"priv_latent": true, "push": out["ext"][..., 0] * scale, "policy_estimate": out["priv_estimate"]})
    if wall:
        force = out["next", "wall", "force"]
        td.update({"wall": torch.linalg.vector_norm(force, dim=-1),
                   "speed": (out["next", "base_lin_vel_w"][..., :2] * out["wall", "normal"][:, :1]).sum(-1)})
    env.close()
    return td


def estimate(estimator, td: TensorDict) -> torch.Tensor:
    with set_recurrent_mode(True):
        return estimator(td.select(*estimator.in_keys).clone(False))["priv_estimate"]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("out_dir")
    parser.add_argument("student")
    parser.add_argument("--epochs", type=int, default=20)
    parser.add_argument("--lr", type=float, default=1e-4)
    parser.add_argument("--action-weight", type=float, default=10.0)
    parser.add_argument("--minibatch", type=int, default=64)
    parser.add_argument("--save", help="write the student's checkpoint with the fine-tuned estimator here (a diagnostic)")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    torch.manual_seed(0)
    train = torch.cat([record(args.student, s, v, k, True).exclude("wall", "speed") for s in TRAIN_SEEDS for v in VELOCITIES for k in KPS]
                      + [record(args.student, 100 * s + i, 1.0, 12.0, False) for s in TRAIN_SEEDS for i in range(4)], 0)
    held = [record(args.student, HELD_OUT, 1.5, k, True) for k in (8.0, 32.0)]
    agent, _, _ = load_agent_from(args.student, *_specs(args.student))
    mean = actor_mean(agent.actor)
    tuned = copy.deepcopy(agent.estimator)
    optimizer = torch.optim.Adam(tuned.parameters(), lr=args.lr)
    for epoch in range(args.epochs):
        total = 0.0
        order = torch.randperm(train.shape[0]).split(args.minibatch)
        for idx in order:
            seq = train[idx]
            pred = estimate(tuned, seq)
            valid = ~seq["is_init"]
            latent = seq["priv_latent"]
            with torch.no_grad():
                target_action = mean_action_on(mean.module, mean.in_keys, seq, "priv_estimate", latent)
            action = mean_action_on(mean.module, mean.in_keys, seq, "priv_estimate", pred)
            loss = masked_mse(pred, latent, valid) + args.action_weight * masked_mse(action, target_action, valid)
            optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(tuned.parameters(), 1.0)
            optimizer.step()
            total += float(loss.detach())
        log.info("epoch %d/%d: loss %.4f", epoch + 1, args.epochs, total / len(order))
    dt = load_policy(args.student, "student").dt
    if args.save:
        ckpt = load_checkpoint(args.student)
        ckpt["modules"]["estimator"] = tuned.state_dict()
        save_checkpoint(args.save, ckpt)
    runs = []
    for td, kp in zip(held, (8.0, 32.0), strict=True):
        with torch.no_grad():
            for label, est in (("original", agent.estimator), ("fine-tuned", tuned)):
                on_est = mean_action_on(mean.module, mean.in_keys, td, "priv_estimate", e := estimate(est, td))
                on_true = mean_action_on(mean.module, mean.in_keys, td, "priv_estimate", td["priv_latent"])
                runs.append({"policy": label, "kp": kp, "dt": dt, "true": td["priv_latent"], "estimate": e,
                             "push": td["push"], "wall": td["wall"], "speed": td["speed"],
                             "gap": torch.linalg.vector_norm(on_est - on_true, dim=-1)})
    weights, r2 = fit_probe(runs[::2])
    table = pd.concat([aligned(r, weights) for r in runs], ignore_index=True).assign(probe_r2=r2)
    out = pathlib.Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "offline.csv", index=False)
    plot(table, out / "offline.png")
    summary(table).to_csv(out / "offline_summary.csv", index=False)
    with pd.option_context("display.width", 200, "display.max_rows", 400):
        log.info("push probe R^2 %.3f\n%s\n%s", r2, table.round(2).to_string(index=False),
                 summary(table).round(3).to_string(index=False))


def _specs(path: str):
    env = load_policy(path, "student").make_env(1, {}, seed=0)
    specs = env.observation_spec, env.action_spec
    env.close()
    return specs


if __name__ == "__main__":
    main()
