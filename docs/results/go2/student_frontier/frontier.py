"""Every student checkpoint measured on evaluation seeds 0 and 1: force-event survival and single-push success
at 100 N.s against the compliance error E (docs/results/go2/student_ema/table.py: mean |ratio - 1| over the six
Kp = 0 push conditions + mean |Kp_fit / Kp - 1| over impedance-id's four gains), each
the mean of the two seeds. Reads each run's seeds-0/1 summary and impulse CSVs; writes frontier.csv and
frontier.png here.

    python docs/results/go2/student_frontier/frontier.py
"""

import pathlib

import matplotlib.pyplot as plt
import pandas as pd

HERE = pathlib.Path(__file__).parent
GO2 = HERE.parent


def run(folder: str, policy: str) -> tuple[str, str, str]:
    """A selection run's seeds-0/1 summary CSV, its impulse CSV per seed, and the checkpoint's label in them."""
    return f"{folder}/seeds01.csv", f"{folder}/seed{{s}}/impulse.csv", policy


# label -> run(...) under docs/results/go2/; the anchored students' diagnostics lie in their teachers' folders
STUDENTS = {
    "facet_student (shipped: roa_torque240 anchor100 + small-push DAgger + wall fine-tune)": (
        "student_wall_finetune/seeds01.csv", "student_wall_finetune/seeds01/seed{s}/impulse/impulse.csv", "shipped"),
    "est_small_push it60 (shipped 2026-12-25 until the evening; roa_torque240 anchor100 + small-push DAgger)": (
        "student_est_small_push/seeds01.csv", "student_est_small_push/seeds01/seed{s}/impulse/impulse.csv", "shipped"),
    "roa_torque240 anchor100 (shipped 2026-12-23 to 25)": (
        "teacher_roa_torque/seeds01_240_it20.csv", "teacher_roa_torque/seeds01_240_it20/seed{s}/impulse/impulse.csv",
        "it20"),
    "roa10_act1 anchor100 (shipped 2026-12-23)": ("teacher_roa10/seeds01_anchor100_it30.csv",
                                                  "teacher_roa10/seeds01_anchor100_it30/seed{s}/impulse/impulse.csv",
                                                  "it30"),
    "student_roa_ppo (shipped 2026-12-20 to 23)": run("student_roa_ppo", "it40"),
    "student_aggregate (shipped before)": run("student_aggregate", "it220"),
    "student_compliant (shipped before that)": run("student_seed1", "shipped"),
    "student_seed1": run("student_seed1", "it260"),
    "student_aggregate_seed1": run("student_aggregate_seed1", "it220"),
    "student_impulse2": run("student_impulse2", "it160"),
    "student_accel": run("student_accel", "it220"),
    "student_accel_seed1": run("student_accel_seed1", "it220"),
    "student_accel_const": run("student_accel_const", "it160"),
    "student_accel_aw4": run("student_accel_aw4", "it220"),
    "student_ppo_cd": run("student_ppo_cd", "it260"),
    "student_ppo": run("student_ppo", "it240"),
    "student_accel_aw4_ppo_cd": run("student_accel_aw4_ppo_cd", "it260"),
    "student_roa": run("student_roa", "it80"),
    "student_roa_ppo_seed1": run("student_roa_ppo_seed1", "it20"),
    "student_roa_ppo_aw4": run("student_roa_ppo_aw4", "it40"),
}
suite = pd.read_csv(GO2 / "impulse/impulse.csv")  # the suite's impulse experiment (seed 0)
RELEASED_100NS = suite[(suite.policy == "FACET (released)") & (suite.impulse_nominal_Ns == 100)].success_rate.item()

rows = []
for label, (summary_csv, impulse_csv, policy) in STUDENTS.items():
    summary = pd.read_csv(GO2 / summary_csv).set_index("policy").loc[policy]
    impulse = pd.concat([pd.read_csv(GO2 / impulse_csv.format(s=s)) for s in (0, 1)])
    at100 = impulse[(impulse.policy == policy) & (impulse.impulse_nominal_Ns == 100)]
    rows.append({"student": label, "results": summary_csv, "checkpoint": policy, "error_E": summary.error_E,
                 "speed_1mps_no_forces": summary.speed_1mps_no_forces,
                 "survival_forces_mean": summary.survival_forces_mean,
                 "success_100Ns": at100.success_rate.mean(), "survival_100Ns": at100.survival_rate.mean()})
table = pd.DataFrame(rows)
table.to_csv(HERE / "frontier.csv", index=False, float_format="%.4f")

fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
for ax, column, target, name in ((axes[0], "survival_forces_mean", 0.95, "target 95 %"),
                                 (axes[1], "success_100Ns", RELEASED_100NS - 0.10, "released FACET - 10 points")):
    for i, row in table.iterrows():
        shipped = row.student.startswith("facet_student")
        ax.scatter(row.error_E, 100 * row[column], marker="*" if shipped else "o", s=160 if shipped else 40,
                   color="C3" if "accel" in row.student else "C2" if "roa" in row.student else "C0",
                   edgecolor="k" if "ppo" in row.student else "none", linewidth=1.5)
        ax.annotate(row.student.split(" ")[0].removeprefix("student_"), (row.error_E, 100 * row[column]), fontsize=7,
                    xytext=(4, 3 if i % 2 else -10), textcoords="offset points")  # alternate: neighbours overlap
    ax.axhline(100 * target, color="grey", linestyle="--", linewidth=1)
    ax.text(ax.get_xlim()[0], 100 * target, " " + name, fontsize=8, va="bottom", color="grey")
    ax.set_xlabel("compliance error E (lower: more compliant, Kp closer to commanded)")
    ax.grid(alpha=0.3)
axes[0].set_ylabel("survival, 20 s with force events (%)")
axes[1].set_ylabel("success, single 100 N·s push (%)")
fig.suptitle("Go2 students, evaluation seeds 0 and 1 (blue: no accelerometer, red: accelerometer, green: the ROA "
             "teacher's; black edge: a PPO phase)", fontsize=10)
fig.tight_layout()
fig.savefig(HERE / "frontier.png", dpi=110)
