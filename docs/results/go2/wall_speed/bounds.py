"""Two bodies without legs against the suite's virtual wall, at the approach speeds our robust reached (go2.md, "Soft
collision"): the collision impulse over the experiment's window of a point of the Go2's mass that meets the wall at
that speed and is left to it (the wall's spring sends it back), and the momentum m v of one that stops dead on
contact, next to our robust's median impulse and the target's 0.4 x of it. Writes bounds.csv next to the summary.
Usage: python docs/results/go2/wall_speed/bounds.py WALL_CSV [BASELINE]   (BASELINE: default "robust")
"""

import pathlib
import sys

import pandas as pd
import torch

from facet_trl.envs.model_builder import load_menagerie_spec
from facet_trl.envs.robots import get_robot
from facet_trl.eval.wall import WallConfig, collision_impulse
from facet_trl.transforms.virtual_wall import wall_force

DT = 1e-4  # s, the point's integration step (the env's is 0.02 s; finer here so the impulse is the wall's alone)

summary_path = pathlib.Path(sys.argv[1])
baseline = sys.argv[2] if len(sys.argv) > 2 else "robust"
base = pd.read_csv(summary_path)
base = base[base["policy"] == baseline].sort_values("command_mps")
mass = float(load_menagerie_spec(get_robot("go2")).compile().body_subtreemass[1])  # the nominal Go2, kg
cfg = WallConfig()
speed = torch.tensor(base["median_approach_speed_mps"].to_numpy(), dtype=torch.float64)
n = len(speed)
pos, vel = torch.zeros(n, 3, dtype=torch.float64), torch.zeros(n, 3, dtype=torch.float64)
vel[:, 0] = speed
origin, normal = torch.zeros(n, 2, dtype=torch.float64), torch.tensor([[1.0, 0.0]], dtype=torch.float64).expand(n, 2)
forces = []
for _ in range(round(2 * cfg.window / DT)):  # semi-implicit Euler from the wall's plane
    f = wall_force(pos, vel, origin, normal, cfg.stiffness, cfg.damping)
    forces.append(f)
    vel = vel + f / mass * DT
    pos = pos + vel * DT
passive = collision_impulse(torch.stack(forces, 1), DT, cfg.window)
rows = pd.DataFrame({"baseline_command_mps": base["command_mps"].to_numpy(), "approach_speed_mps": speed.numpy(),
                     "baseline_impulse_Ns": base["median_impulse_Ns"].to_numpy(), "mass_kg": mass,
                     "passive_impulse_Ns": passive.numpy(), "dead_stop_impulse_Ns": (mass * speed).numpy()})
rows["target_Ns"] = 0.4 * rows["baseline_impulse_Ns"]
for key in ("passive_impulse_Ns", "dead_stop_impulse_Ns", "target_Ns"):
    rows[key.replace("_Ns", "_ratio")] = rows[key] / rows["baseline_impulse_Ns"]
out = summary_path.with_name("bounds.csv")
rows.round(4).to_csv(out, index=False)
print(rows.round(3).to_string(index=False))
