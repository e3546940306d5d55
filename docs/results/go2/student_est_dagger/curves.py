"""rule.txt step 3: the estimator's losses (latent MSE, the teacher actor's action MSE) and the reward per step of the
DAgger branch, per iteration, as a PNG; the mean of its first and last five estimator iterations as CSV on stdout.

    python docs/results/go2/student_est_dagger/curves.py --png OUT.png runs/student_est_dagger/metrics.csv
"""

import argparse

import matplotlib.pyplot as plt
import pandas as pd

PANELS = {"estimator_latent_loss": "estimator: latent MSE", "estimator_action_loss": "estimator: teacher-action MSE",
          "reward": "reward per step"}

parser = argparse.ArgumentParser()
parser.add_argument("--png", required=True)
parser.add_argument("metrics", help="the branch's metrics.csv (its source run's iterations first, no estimator loss)")
args = parser.parse_args()
m = pd.read_csv(args.metrics)
fig, axes = plt.subplots(1, len(PANELS), figsize=(13, 3.6))
for ax, (key, title) in zip(axes, PANELS.items()):
    ax.plot(m.iteration, m[key], marker=".")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("iteration (the shipped student: 20)")
fig.tight_layout()
fig.savefig(args.png, dpi=110)
trained = m.dropna(subset=["estimator_loss"])
parts = {"first_5": trained.head(5), "last_5": trained.tail(5), "ppo_before": m[m.estimator_loss.isna()].tail(5)}
rows = [{"iterations": name, **{k: part[k].mean() for k in [*PANELS, "falls"]}} for name, part in parts.items()]
print(pd.DataFrame(rows).round(5).to_csv(index=False), end="")
