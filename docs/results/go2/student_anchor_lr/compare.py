"""rule.txt step 3: two student runs per iteration, the anchor term (MSE of the student's mean action to its teacher's),
the approximate KL, the reward per step and the velocity-tracking reward term, as a PNG, and a summary as CSV on stdout.

    python docs/results/go2/student_anchor_lr/compare.py --png OUT.png LABEL=metrics.csv LABEL=metrics.csv
"""

import argparse

import matplotlib.pyplot as plt
import pandas as pd

PANELS = {"teacher_action_loss": "anchor term (action MSE to the teacher)", "kl_approx": "approximate KL",
          "reward": "reward per step", "reward_terms/impedance_vel": "reward term impedance_vel"}

parser = argparse.ArgumentParser()
parser.add_argument("--png", required=True)
parser.add_argument("runs", nargs="+", help="LABEL=PATH of a run's metrics.csv")
args = parser.parse_args()
fig, axes = plt.subplots(1, len(PANELS), figsize=(16, 3.6))
rows = []
for run in args.runs:
    label, path = run.split("=", 1)
    m = pd.read_csv(path)
    for ax, (key, title) in zip(axes, PANELS.items()):
        ax.plot(m.iteration, m[key], label=label)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("iteration")
    first, last = m[m.iteration <= 5], m[m.iteration > m.iteration.max() - 5]
    rows.append({"run": label, "iterations": int(m.iteration.max()), "lr_mean": m.lr_mean.mean(),
                 "anchor_2_5": first[first.iteration >= 2].teacher_action_loss.mean(),
                 "anchor_last_5": last.teacher_action_loss.mean(), "kl_mean": m.kl_approx.mean(),
                 "reward_last_5": last.reward.mean(), "falls_per_iteration_median": m.falls.median()})
axes[0].legend()
fig.tight_layout()
fig.savefig(args.png, dpi=110)
print(pd.DataFrame(rows).round(5).to_csv(index=False), end="")
