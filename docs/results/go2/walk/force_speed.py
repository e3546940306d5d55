"""Where the speed under force events goes (go2_students.md, "The teacher fine-tuned toward the accelerometer-and-torque
estimator"): the walk experiment's 1.0 m/s command with the training force distribution (64 envs, 20 s, from 2 s
on, the envs that stayed up), its per-step forward speed (base frame) split by what acts on the robot: no force
for at least 1 s ("calm"), the 2 s after an impulse starts, and constant forces by their forward component in the
heading frame (pushing back, under 10 N either way, pushing forward); and the slope of speed on that component
under constant forces (m/s per N; a robot that follows its damper moves at F/Kd faster, 1/Kd). One CSV row per
policy on stdout.

    python docs/results/go2/walk/force_speed.py [--seed S] LABEL=POLICY [LABEL=POLICY ...]
"""

import argparse

import pandas as pd
import torch

from facet_trl.eval.policies import load_policy, rollout
from facet_trl.eval.scenes import survived
from facet_trl.eval.walk import WalkConfig, walk_env_overrides
from facet_trl.transforms import FixedCommand, ImpedanceCommand

parser = argparse.ArgumentParser()
parser.add_argument("--seed", type=int, default=2)
parser.add_argument("--envs", type=int, default=64)
parser.add_argument("--seconds", type=float, default=20.0)
parser.add_argument("policies", nargs="+")
args = parser.parse_args()
cfg = WalkConfig(seconds=args.seconds, num_envs=args.envs, seed=args.seed)
rows = []
for spec in args.policies:
    name, path = spec.split("=", 1)
    pol = load_policy(path, name)
    steps, dt = pol.steps(cfg.seconds), pol.dt
    env = pol.make_env(cfg.num_envs, walk_env_overrides(cfg, steps), seed=cfg.seed)
    env.transform_of(ImpedanceCommand).set_fixed(FixedCommand("velocity", kp=cfg.kp, mass=cfg.mass, velocity=(1.0, 0.0)))
    env.set_seed(cfg.seed)
    out = rollout(pol, env, steps, name)
    env.close()
    alive = survived(out)
    v = out["next", "base_lin_vel_b"][alive][..., 0]
    kind = out["forces", "kind"][alive]
    force = out["next", "applied_ext_force"][alive]
    yaw = out["next", "base_yaw"][alive][..., 0]
    forward = torch.cos(yaw) * force[..., 0] + torch.sin(yaw) * force[..., 1]
    first = int(cfg.since / dt)
    # steps since a force last acted, and since an impulse started
    quiet, after_impulse = torch.zeros_like(v), torch.full_like(v, 1e9)
    for t in range(1, v.shape[1]):
        quiet[:, t] = torch.where(kind[:, t] == 0, quiet[:, t - 1] + dt, 0.0)
        started = (kind[:, t] == 2) & (kind[:, t - 1] != 2)
        after_impulse[:, t] = torch.where(started, 0.0, after_impulse[:, t - 1] + dt)
    window = torch.zeros_like(v, dtype=torch.bool)
    window[:, first:] = True
    const = window & (kind == 1)
    x, y = forward[const], v[const]
    slope = float(((x - x.mean()) * (y - y.mean())).sum() / ((x - x.mean()) ** 2).sum()) if const.sum() > 1 else float("nan")
    masks = {"all": window, "calm": window & (kind == 0) & (quiet >= 1.0),
             "after_impulse_2s": window & (after_impulse < 2.0),
             "constant_back": const & (forward < -10), "constant_small": const & (forward.abs() <= 10),
             "constant_forward": const & (forward > 10)}
    row = {"policy": name, "envs_up": int(alive.sum())}
    for key, mask in masks.items():
        row[f"speed_{key}"] = float(v[mask].mean()) if mask.any() else float("nan")
        row[f"share_{key}"] = float(mask.sum() / window.sum())
    row["slope_mps_per_N"] = slope
    rows.append(row)
print(pd.DataFrame(rows).round(4).to_csv(index=False), end="")
