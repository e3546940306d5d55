"""One row per checkpoint of the outputs of select.sh: speed at 1.0 m/s without force events, survival with
them (mean of 0.5 / 1.0 / 1.5 m/s), mean compliance ratio, and whether rule.txt's candidate conditions hold.
With ``--png FILE`` also plots the three against the checkpoints' iterations (labels ``itNNN``).

    python docs/results/go2/student_compliant/table.py [--png FILE] OUT_DIR [OUT_DIR ...]   (prints CSV)
"""

import argparse
import pathlib

import matplotlib.pyplot as plt
import pandas as pd

parser = argparse.ArgumentParser()
parser.add_argument("--png")
parser.add_argument("outs", nargs="+", type=pathlib.Path)
args = parser.parse_args()
rows = []
for out in args.outs:
    forces = pd.read_csv(out / "forces/walk/walk.csv")
    calm = pd.read_csv(out / "no_forces/walk/walk.csv")
    compliance = pd.read_csv(out / "compliance/compliance.csv")
    for policy, walk in forces.groupby("policy", sort=False):
        speed = calm[(calm.policy == policy) & (calm.command_mps == 1.0)].forward_speed_mps.item()
        survival = walk.survival_rate.mean()
        rows.append({"policy": policy, "speed_1mps_no_forces": speed, "survival_forces_mean": survival,
                     **{f"survival_forces_{v:g}": s for v, s in zip(walk.command_mps, walk.survival_rate)},
                     "compliance_ratio_mean": compliance[compliance.policy == policy].ratio.mean(),
                     "candidate": abs(speed - 1.0) <= 0.15 and survival >= 0.90})
table = pd.DataFrame(rows)
print(table.to_csv(index=False, float_format="%.4f"), end="")
if args.png:
    table = table[table.policy.str.fullmatch(r"it\d+")]
    iteration = table.policy.str[2:].astype(int)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.5), constrained_layout=True)
    for ax, key, title, band in zip(axes, ("speed_1mps_no_forces", "survival_forces_mean", "compliance_ratio_mean"),
                                    ("speed at 1.0 m/s, no force events", "survival with force events (mean)",
                                     "compliance: speed / (F/Kd), mean"), ((0.85, 1.15), (0.90, 1.0), (0.75, 1.25))):
        ax.plot(iteration, table[key], "o-")
        ax.axhspan(*band, color="tab:green", alpha=0.15)
        ax.set(title=title, xlabel="iteration")
    fig.savefig(args.png, dpi=110)
