"""Single-push success and survival against the impulse: the accelerometer students' iterations 220 (student_accel
and student_accel_seed1, training seeds 0 and 1) and the shipped student
(`student_aggregate`), each the mean of evaluation seeds 0 and 1, beside the suite's released FACET and our robust
(seed 0, docs/results/go2/impulse/impulse.csv).

    python docs/results/go2/student_accel/impulse.py   (writes docs/results/go2/student_accel/impulse.png)
"""

import pathlib

import matplotlib.pyplot as plt
import pandas as pd

HERE = pathlib.Path(__file__).parent
suite = pd.read_csv(HERE.parent / "impulse/impulse.csv")
curves = {
    "student_accel it220 (seeds 0, 1)": pd.concat([pd.read_csv(HERE / f"seed{s}/impulse.csv") for s in (0, 1)]),
    "student_accel_seed1 it220 (seeds 0, 1)": pd.concat(
        [pd.read_csv(HERE.parent / f"student_accel_seed1/seed{s}/impulse.csv") for s in (0, 1)]),
    "facet_student, shipped (seeds 0, 1)": pd.concat(
        [pd.read_csv(HERE.parent / f"student_aggregate/seed{s}/impulse.csv") for s in (0, 1)]),
    "FACET (released, seed 0)": suite[suite.policy == "FACET (released)"],
    "robust (ours, seed 0)": suite[suite.policy == "robust"],
}
fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
for label, df in curves.items():
    mean = df.groupby("impulse_nominal_Ns")[["success_rate", "survival_rate"]].mean()
    for ax, column in zip(axes, mean.columns):
        ax.plot(mean.index, 100 * mean[column], marker="o", label=label)
for ax, title in zip(axes, ("success (no non-foot contact)", "survival")):
    ax.set(title=title, xlabel="impulse (N·s), lateral, walking at 1.5 m/s", ylim=(-3, 103))
    ax.grid(alpha=0.3)
axes[0].set_ylabel("% of 64 envs")
axes[0].legend(fontsize=8)
fig.tight_layout()
fig.savefig(HERE / "impulse.png", dpi=110)
