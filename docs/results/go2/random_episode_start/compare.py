"""Two runs' first iterations side by side: the episodes ended, the critic loss, the explained variance and the
reward per step per iteration (rule_randlen.txt's measures), as a PNG, and their summary as CSV on stdout.

    python docs/results/go2/random_episode_start/compare.py --png OUT.png LABEL=metrics.csv LABEL=metrics.csv
"""

import argparse

import matplotlib.pyplot as plt
import pandas as pd

parser = argparse.ArgumentParser()
parser.add_argument("--png", required=True)
parser.add_argument("--iterations", type=int, default=60)
parser.add_argument("runs", nargs="+", help="LABEL=PATH of a run's metrics.csv")
args = parser.parse_args()
panels = (("episodes_ended", "episodes ended"), ("loss_critic", "critic loss"),
          ("explained_variance", "explained variance"), ("reward", "reward per step"))
fig, axes = plt.subplots(1, len(panels), figsize=(16, 3.6))
rows = []
for run in args.runs:
    label, path = run.split("=", 1)
    m = pd.read_csv(path)
    m = m[m.iteration <= args.iterations]
    for ax, (key, title) in zip(axes, panels):
        ax.plot(m.iteration, m[key], label=label)
        ax.set_title(title)
        ax.set_xlabel("iteration")
    after = m[m.iteration > 5]
    rows.append({"run": label, "max_episodes_ended": int(m.episodes_ended.max()),
                 "iteration_of_max_ended": int(m.iteration[m.episodes_ended.idxmax()]),
                 "max_critic_loss_after_5": after.loss_critic.max(),
                 "min_explained_variance_after_5": after.explained_variance.min(),
                 "reward_per_step_41_60": m[m.iteration > 40].reward.mean(),
                 "falls_per_iteration_median": m.falls.median()})
axes[1].set_yscale("log")
axes[0].legend()
fig.tight_layout()
fig.savefig(args.png, dpi=110)
print(pd.DataFrame(rows).round(4).to_csv(index=False), end="")
