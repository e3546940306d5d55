"""One row per checkpoint of the outputs of select.sh, with rule.txt's measures: speed at 1.0 m/s without force
events, survival with them (mean of 0.5 / 1.0 / 1.5 m/s), the compliance ratios and impedance-id's fitted Kp, the
two compliance targets, the error E and whether the candidate conditions hold. Several OUT_DIRs (one seed each)
are averaged per policy. With ``--png FILE`` also plots the measures against the iterations (labels ``itNNN``, or ``RUN_itNNN``
for several runs: one line style per run).
Outputs without impedance-id (select.sh without ``EXTRA=impedance-id``, as for student_compliant) give the
speed, survival and compliance columns and the candidate only.

    python docs/results/go2/student_ema/table.py [--png FILE] OUT_DIR [OUT_DIR ...]   (prints CSV)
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
    impedance_csv = out / "impedance-id/impedance_id.csv"
    impedance = pd.read_csv(impedance_csv) if impedance_csv.exists() else None
    for policy, walk in forces.groupby("policy", sort=False):
        ratio = compliance[compliance.policy == policy].ratio.to_numpy()
        row = {"policy": policy,
               "speed_1mps_no_forces": calm[(calm.policy == policy) & (calm.command_mps == 1.0)]
               .forward_speed_mps.item(),
               "survival_forces_mean": walk.survival_rate.mean(),
               **{f"survival_forces_{v:g}": s for v, s in zip(walk.command_mps, walk.survival_rate)},
               "compliance_ratio_mean": ratio.mean(), "compliance_ratio_min": ratio.min(),
               "compliance_ratio_max": ratio.max()}
        if impedance is not None:
            imp = impedance[impedance.policy == policy]
            kp_error = (imp.kp_fit / imp.kp_cmd - 1).to_numpy()
            row |= {**{f"kp_error_{k:g}": e for k, e in zip(imp.kp_cmd, kp_error)},
                    "error_E": abs(ratio - 1).mean() + abs(kp_error).mean()}
        rows.append(row)
table = pd.DataFrame(rows).groupby("policy", sort=False).mean().reset_index()
kp_cols = [c for c in table if c.startswith("kp_error_")]
table["compliance_ok"] = (table.compliance_ratio_min >= 0.75) & (table.compliance_ratio_max <= 1.25)
if kp_cols:
    table["impedance_ok"] = (table[kp_cols].abs() <= 0.30).all(axis=1)
    table["score"] = table.compliance_ok.astype(int) + table.impedance_ok.astype(int)
table["candidate"] = ((table.speed_1mps_no_forces - 1.0).abs() <= 0.15) & (table.survival_forces_mean >= 0.90)
print(table.to_csv(index=False, float_format="%.4f"), end="")
if args.png:
    parsed = table.policy.str.extract(r"^(?:(?P<run>.+)_)?it(?P<iteration>\d+)$")
    table = table.assign(run=parsed.run.fillna(""), iteration=pd.to_numeric(parsed.iteration))
    table = table[table.iteration.notna()]
    panels = [("speed at 1.0 m/s, no force events", ["speed_1mps_no_forces"], (0.85, 1.15)),
              ("survival with force events (mean)", ["survival_forces_mean"], (0.90, 1.0)),
              ("compliance: speed / (F/Kd), mean and range",
               ["compliance_ratio_mean", "compliance_ratio_min", "compliance_ratio_max"], (0.75, 1.25))]
    if kp_cols:
        panels.append(("impedance-id: Kp_fit / Kp - 1", kp_cols, (-0.30, 0.30)))
    fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels), 3.5), constrained_layout=True)
    styles = dict(zip(table.run.unique(), ["o-", "s--", "^:", "d-."]))
    for ax, (title, keys, band) in zip(axes, panels):
        for run, rows in table.groupby("run", sort=False):
            for color, key in enumerate(keys):
                label = key.replace("kp_error_", "Kp ").replace("compliance_ratio_", "")
                ax.plot(rows.iteration, rows[key], styles[run], color=f"C{color}",
                        label=" ".join(filter(None, [run, label])) if len(keys) > 1 or len(styles) > 1 else None)
        ax.axhspan(*band, color="tab:green", alpha=0.15)
        ax.set(title=title, xlabel="iteration")
        if len(keys) > 1 or len(styles) > 1:
            ax.legend(fontsize=7)
    fig.savefig(args.png, dpi=110)
