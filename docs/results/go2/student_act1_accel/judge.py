"""Issue 6's seven student targets for each FACET policy of fresh.sh's outputs, on the means over its seeds
(rule.txt, step 2): (a) 1.0 m/s within +-0.15 without and with force events (``--walk-target calm``: without
them, the issue's reading since docs/results/go2/teacher_roa_torque/rule_fresh78.txt; the speed with them is in the
CSV either way), (b) >= 95 % survival, (c) >= 80 % success where our robust first drops below 50 %, (d) success
>= the released FACET's - 10 points at every level, (e) median wall impulse <= 0.4 x our robust's at every Kp,
decreasing with Kp, (f) the six Kp = 0 pushes within 25 % of F/Kd, (g) impedance-id's fitted Kp within 30 %.

    python docs/results/go2/student_act1_accel/judge.py [--walk-target both|calm] OUT_DIR [OUT_DIR ...]   (prints CSV)
"""

import argparse
import pathlib

import pandas as pd

ROBUST, RELEASED = "robust", "FACET (released)"


def seed_mean(outs: list[pathlib.Path], name: str, keys: list[str]) -> pd.DataFrame:
    """The CSV ``name`` of every OUT_DIR, averaged over them per ``keys``."""
    frames = pd.concat([pd.read_csv(out / name) for out in outs])
    return frames.groupby(keys, sort=False, dropna=False).mean(numeric_only=True).reset_index()


def judge(outs: list[pathlib.Path], walk_target: str = "both") -> pd.DataFrame:
    forces = seed_mean(outs, "forces/walk/walk.csv", ["policy", "command_mps"])
    calm = seed_mean(outs, "no_forces/walk/walk.csv", ["policy", "command_mps"])
    impulse = seed_mean(outs, "impulse/impulse.csv", ["policy", "impulse_nominal_Ns"])
    wall = seed_mean(outs, "wall/wall.csv", ["policy", "kp"])
    compliance = seed_mean(outs, "compliance/compliance.csv", ["policy", "kd", "force_N"])
    impedance = seed_mean(outs, "impedance-id/impedance_id.csv", ["policy", "kp_cmd"])
    robust_curve = impulse[impulse.policy == ROBUST].sort_values("impulse_nominal_Ns")
    level = robust_curve[robust_curve.success_rate < 0.5].impulse_nominal_Ns.iloc[0]
    released = impulse[impulse.policy == RELEASED].set_index("impulse_nominal_Ns").success_rate
    robust_wall = wall[wall.policy == ROBUST].median_impulse_Ns.item()
    rows = []
    for policy in compliance.policy.unique():
        speed = [frame[(frame.policy == policy) & (frame.command_mps == 1.0)].forward_speed_mps.item()
                 for frame in (calm, forces)]
        curve = impulse[impulse.policy == policy].set_index("impulse_nominal_Ns").success_rate
        impulses = wall[wall.policy == policy].sort_values("kp").median_impulse_Ns.to_numpy()
        ratios = compliance[compliance.policy == policy].ratio.to_numpy()
        kp = impedance[impedance.policy == policy]
        kp_error = (kp.kp_fit / kp.kp_cmd - 1).to_numpy()
        survival = forces[forces.policy == policy].survival_rate.mean()
        row = {"policy": policy, "speed_no_forces": speed[0], "speed_forces": speed[1], "survival": survival,
               "robust_below_half_Ns": level, "success_there": curve[level],
               "worst_gap_to_released": (curve - released).min(),
               **{f"wall_ratio_kp{k:g}": i / robust_wall for k, i in zip(sorted(kp.kp_cmd), impulses)},
               "compliance_min": ratios.min(), "compliance_max": ratios.max(),
               "kp_error_max": abs(kp_error).max()}
        judged = speed if walk_target == "both" else speed[:1]
        row |= {"a": all(abs(s - 1.0) <= 0.15 for s in judged), "b": survival >= 0.95,
                "c": curve[level] >= 0.8, "d": row["worst_gap_to_released"] >= -0.10,
                "e": bool((impulses <= 0.4 * robust_wall).all() and (pd.Series(impulses).diff().dropna() < 0).all()),
                "f": bool((abs(ratios - 1) <= 0.25).all()), "g": bool((abs(kp_error) <= 0.30).all())}
        row["targets_met"] = sum(row[k] for k in "abcdefg")
        rows.append(row)
    return pd.DataFrame(rows)


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--walk-target", choices=("both", "calm"), default="both",
                        help="(a) on the speed without and with force events (both) or without them (calm)")
    parser.add_argument("outs", nargs="+", type=pathlib.Path)
    args = parser.parse_args()
    print(judge(args.outs, args.walk_target).to_csv(index=False, float_format="%.4g"), end="")
