"""The seed-2 table of rule.txt step 1: for each FACET policy of OUT_DIR (select.sh's walk, compliance and
impedance-id outputs, and the wall sweep's matched.csv), the rule's readings and whether it is a candidate.

    python docs/results/go2/student_est_wall/table.py OUT_DIR [CONTROL]   (prints CSV; CONTROL: default "shipped")
"""

import pathlib
import sys

import pandas as pd

out = pathlib.Path(sys.argv[1])
control = sys.argv[2] if len(sys.argv) > 2 else "shipped"
forces = pd.read_csv(out / "forces/walk/walk.csv")
calm = pd.read_csv(out / "no_forces/walk/walk.csv")
compliance = pd.read_csv(out / "compliance/compliance.csv")
impedance = pd.read_csv(out / "impedance-id/impedance_id.csv")
matched = pd.read_csv(out / "wall_speed/wall/matched.csv")
matched = matched[matched.baseline_command_mps == 1.5].set_index(["policy", "kp"]).ratio
rows = []
for policy in compliance.policy.unique():
    ratios = compliance[compliance.policy == policy].ratio
    kp = impedance[impedance.policy == policy]
    kp_error = ((kp.kp_fit - kp.kp_cmd) / kp.kp_cmd).abs()
    wall = matched.loc[policy]
    row = {
        "policy": policy,
        "speed_1mps_no_forces": calm[(calm.policy == policy) & (calm.command_mps == 1.0)].forward_speed_mps.item(),
        "survival_forces_mean": forces[forces.policy == policy].survival_rate.mean(),
        "pushes_within_25pct": int(((ratios - 1).abs() <= 0.25).sum()),
        "compliance_ratio_min": ratios.min(), "compliance_ratio_max": ratios.max(),
        "kp_error_max": kp_error.max(),
        **{f"wall_matched_kp{k:g}": wall.loc[k] for k in wall.index},
    }
    row["candidate"] = bool(
        (wall <= 0.40).all() and abs(row["speed_1mps_no_forces"] - 1.0) <= 0.15
        and row["survival_forces_mean"] >= 0.95 and row["kp_error_max"] <= 0.30 and row["pushes_within_25pct"] >= 5)
    rows.append(row)
table = pd.DataFrame(rows)
control_wall = matched.loc[control]
for i, row in table.iterrows():  # rule.txt's wall answer against the control, as spring/rule.txt's
    below = control_wall - matched.loc[row.policy]
    table.loc[i, "wall_answer"] = ("-" if row.policy == control else "reads the wall better" if (below >= 0.03).all()
                                   else "no" if not (below >= 0.03).any() else "unclear")
print(table.to_csv(index=False, float_format="%.4f"), end="")
