"""Can the student's estimator read the wall sooner from its inputs? An offline upper bound.

The shipped student walks into the wall experiment's wall (closed loop, its own estimate) at the commanded
``VELOCITIES`` x ``KPS`` on the training seeds, and under the training force events at 1.0 m/s (``--data eval``;
``--data training``: as many walls met at speed under commands drawn from the training ranges, and the force
events under the env's own random commands, :func:`training_data`; ``--data mixed``: those walls beside as many
rollouts under the student's own training force events, :func:`mixed_data`); a copy of
its estimator is then fine-tuned on those recorded inputs (whole 5 s sequences from the reset, the recipe's
loss: the latent's MSE plus ``--action-weight`` x the actor's squared action error, masked at the reset) for
``--epochs`` passes. With ``--distill`` the target of the rollouts without a wall is the student's own estimate
there instead of the true latent (learning the walls without forgetting what the estimate was elsewhere). On a held-out seed's wall rollouts (the same inputs) the original and the fine-tuned
estimates are read with timecourse.py's push probe (fitted on the true latents of the held-out rollouts) from
0.2 s before the first contact to 0.5 s after it. Open loop: the fine-tuned estimate does not act.

Usage: python docs/results/go2/wall_timecourse/offline.py OUT_DIR STUDENT.pt [--data eval|training|mixed] [--epochs 20] [--save OUT.pt]
Writes OUT_DIR/offline.csv (timecourse.py's columns, policy = original / fine-tuned), OUT_DIR/offline_summary.csv
(timecourse.py's summary) and OUT_DIR/offline.png.
"""

from __future__ import annotations

import argparse
import copy
import logging
import pathlib
import sys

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
from timecourse import fit_probe, write

log = logging.getLogger("wall_offline")
VELOCITIES, KPS = (1.0, 1.25, 1.5, 1.75), (8.0, 16.0, 24.0, 32.0)
TRAIN_SEEDS, HELD_OUT = (10, 11), 2


def record(path: str, seed: int, command: FixedCommand | None, wall: float | None, own_forces: bool = False) -> TensorDict:
    """Inputs, true latent and push of the student's 5 s rollout (64 envs) under ``command`` (None: the env's own
    random commands) with a wall ``wall`` m ahead (None: force events instead: the default training force events,
    or with ``own_forces`` those of the student's own training config)."""
    policy = load_policy(path, "student")
    cfg = WallConfig(seed=seed) if wall is None else WallConfig(distance=wall, seed=seed)
    steps = policy.steps(cfg.seconds)
    overrides = {"env": {"max_episode_steps": steps + 10}}
    if wall is None:
        forces = policy.env_cfg.forces if own_forces else ExternalForcesConfig()
        overrides["forces"] = {**to_dict(forces), "curriculum_steps": 0}
    env = policy.make_env(cfg.num_envs, overrides, seed=seed)
    if wall is not None:
        add_wall(env, cfg)
    agent, _, _ = load_agent_from(path, env.observation_spec, env.action_spec)
    agent.policy.eval()
    policy.module = agent.policy
    if command is not None:
        env.transform_of(ImpedanceCommand).set_fixed(command)
    env.set_seed(seed)
    what = "random commands" if command is None else f"{command.velocity[0]:.2f} m/s Kp {command.kp:.1f} mass {command.mass:g}"
    out = rollout(policy, env, steps, f"seed {seed} {'force events' if wall is None else f'wall {wall:.2f} m'} {what}")
    scale = env.transform_of(ObservationGroups).cfg.ext_force_scale
    keys = {*agent.estimator.in_keys, *actor_mean(agent.actor).in_keys} - {"priv_estimate"}
    with torch.no_grad():
        true = agent.encoder(out.select("priv", "ext").clone())["priv_latent"]
    td = out.select(*keys).clone()
    td["estimator_hx"] = torch.zeros_like(td["estimator_hx"])
    td.update({"priv_latent": true, "push": out["ext"][..., 0] * scale, "policy_estimate": out["priv_estimate"],
               "from_wall": torch.full((*td.shape, 1), wall is not None)})
    if wall is not None:
        force = out["next", "wall", "force"]
        td.update({"wall": torch.linalg.vector_norm(force, dim=-1),
                   "speed": (out["next", "base_lin_vel_w"][..., :2] * out["wall", "normal"][:, :1]).sum(-1)})
    env.close()
    return td


def velocity(speed: float, kp: float, mass: float = 1.0) -> FixedCommand:
    return FixedCommand("velocity", kp=kp, mass=mass, velocity=(speed, 0.0))


def eval_data(path: str) -> list[TensorDict]:
    """The eval's wall (2 m, mass 1) at its grid of speeds and gains; the force events at 1.0 m/s."""
    walls = [record(path, s, velocity(v, k), 2.0) for s in TRAIN_SEEDS for v in VELOCITIES for k in KPS]
    return walls + [record(path, 100 * s + i, velocity(1.0, 12.0), None) for s in TRAIN_SEEDS for i in range(4)]


def walls_at_speed(path: str) -> list[TensorDict]:
    """Walls met at speed under commands drawn from the training ranges (speed 1.0-1.5 m/s, Kp 4-32, mass 1/2/4,
    the wall 0.5-2.5 m ahead; one draw per rollout)."""
    walls = []
    for s in TRAIN_SEEDS:
        for j in range(len(VELOCITIES) * len(KPS)):
            g = torch.Generator().manual_seed(1000 * s + j)
            speed, kp, distance = (float(lo + (hi - lo) * torch.rand((), generator=g))
                                   for lo, hi in ((1.0, 1.5), (4.0, 32.0), (0.5, 2.5)))
            mass = (1.0, 2.0, 4.0)[int(torch.randint(3, (), generator=g))]
            walls.append(record(path, 1000 * s + j, velocity(speed, kp, mass), distance))
    return walls


def training_data(path: str) -> list[TensorDict]:
    """:func:`walls_at_speed`; the default force events under the env's own random commands."""
    return walls_at_speed(path) + [record(path, 100 * s + i, None, None) for s in TRAIN_SEEDS for i in range(4)]


def mixed_data(path: str) -> list[TensorDict]:
    """:func:`walls_at_speed`, beside as many rollouts under the student's own training force events (the shipped
    student's: constant pushes of +-15 N) and the env's own random commands."""
    own = [record(path, 100 * s + i, None, None, own_forces=True) for s in TRAIN_SEEDS for i in range(len(VELOCITIES) * len(KPS))]
    return walls_at_speed(path) + own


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
    parser.add_argument("--data", choices=("eval", "training", "mixed"), default="eval",
                        help="eval: the eval's wall grid; training: walls met at speed under training-range commands; "
                             "mixed: those walls beside as many rollouts under the student's own training force events")
    parser.add_argument("--distill", action="store_true",
                        help="target the student's own estimate, not the true latent, in the rollouts without a wall")
    parser.add_argument("--save", help="write the student's checkpoint with the fine-tuned estimator here (a diagnostic)")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    torch.manual_seed(0)
    data = {"eval": eval_data, "training": training_data, "mixed": mixed_data}[args.data](args.student)
    train = torch.cat([td.exclude("wall", "speed") for td in data], 0)
    held = [record(args.student, HELD_OUT, velocity(1.5, k), 2.0) for k in (8.0, 32.0)]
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
            if args.distill:
                latent = torch.where(seq["from_wall"], latent, seq["policy_estimate"])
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
    log.info("push probe R^2 on held-out true latents: %.3f", r2)
    write(runs, weights, r2, pathlib.Path(args.out_dir), "offline", "offline_summary")


def _specs(path: str):
    env = load_policy(path, "student").make_env(1, {}, seed=0)
    specs = env.observation_spec, env.action_spec
    env.close()
    return specs


if __name__ == "__main__":
    main()
