"""The wall impulse of each FACET policy and Kp at the approach speed of our robust baseline (go2.md, "Soft collision").

Reads the wall experiment's summary swept over commanded velocities (`go2_eval.sh wall-speed`); for every command,
interpolates each policy's median impulse (linearly in its median approach speed) at the speed our robust reached
at that command, and divides by the robust's median impulse there. Writes matched.csv next to the summary.
Usage: python docs/results/go2/wall_speed/matched.py WALL_CSV [BASELINE]   (BASELINE: default "robust")
"""

import math
import pathlib
import sys

import numpy as np
import pandas as pd

summary_path = pathlib.Path(sys.argv[1])
baseline = sys.argv[2] if len(sys.argv) > 2 else "robust"
summary = pd.read_csv(summary_path)
base = summary[summary["policy"] == baseline].sort_values("command_mps")
rows = []
for (name, kp), curve in summary[summary["policy"] != baseline].groupby(["policy", "kp"], sort=False, dropna=False):
    curve = curve.dropna(subset=["median_approach_speed_mps"]).sort_values("median_approach_speed_mps")
    speeds, impulses = curve["median_approach_speed_mps"].to_numpy(), curve["median_impulse_Ns"].to_numpy()
    for _, b in base.iterrows():
        v = b["median_approach_speed_mps"]
        inside = len(speeds) > 1 and speeds[0] <= v <= speeds[-1]
        impulse = float(np.interp(v, speeds, impulses)) if inside else math.nan  # no extrapolation
        rows.append({"policy": name, "kp": kp, "baseline_command_mps": b["command_mps"], "approach_speed_mps": v,
                     "baseline_impulse_Ns": b["median_impulse_Ns"], "impulse_Ns": impulse,
                     "ratio": impulse / b["median_impulse_Ns"]})
table = pd.DataFrame(rows)
table.to_csv(summary_path.parent / "matched.csv", index=False)
print(table.round(3).to_string(index=False))
