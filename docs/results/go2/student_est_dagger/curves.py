"""rule.txt step 3: the estimator's losses (latent MSE, the teacher actor's action MSE and, where a run has it, the
reference term) and the reward per step of DAgger branches, per iteration, as a PNG; the mean of each run's first and
last five estimator iterations as CSV on stdout.

    python docs/results/go2/student_est_dagger/curves.py --png OUT.png runs/student_est_dagger/metrics.csv
    python docs/results/go2/student_est_dagger/curves.py --png OUT.png A=runs/a/metrics.csv B=runs/b/metrics.csv
"""

import argparse

import matplotlib.pyplot as plt
import pandas as pd

PANELS = {"estimator_latent_loss": "estimator: latent MSE", "estimator_action_loss": "estimator: teacher-action MSE",
          "estimator_reference_loss": "estimator: reference term", "reward": "reward per step"}

parser = argparse.ArgumentParser()
parser.add_argument("--png", required=True)
parser.add_argument("metrics", nargs="+",
                    help="[LABEL=]a branch's metrics.csv (its source run's iterations first, no estimator loss)")
args = parser.parse_args()
runs = dict(m.split("=", 1) if "=" in m else ("", m) for m in args.metrics)
frames = {label: pd.read_csv(path) for label, path in runs.items()}
panels = {k: v for k, v in PANELS.items() if any(k in m for m in frames.values())}
fig, axes = plt.subplots(1, len(panels), figsize=(3.3 * len(panels) + 0.8, 3.6))
for ax, (key, title) in zip(axes, panels.items()):
    for label, m in frames.items():
        if key in m:
            ax.plot(m.iteration, m[key], marker=".", label=label or None)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("iteration (the shipped student: 20)")
if any(frames):
    axes[0].legend(fontsize=8)
fig.tight_layout()
fig.savefig(args.png, dpi=110)
rows = []
for label, m in frames.items():
    trained = m.dropna(subset=["estimator_loss"])
    parts = {"first_5": trained.head(5), "last_5": trained.tail(5), "ppo_before": m[m.estimator_loss.isna()].tail(5)}
    keys = [k for k in [*panels, "falls"] if k in m]
    rows += [{**({"run": label} if label else {}), "iterations": name, **{k: part[k].mean() for k in keys}}
             for name, part in parts.items()]
print(pd.DataFrame(rows).round(5).to_csv(index=False), end="")
