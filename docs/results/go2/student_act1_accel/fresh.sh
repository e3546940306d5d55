#!/bin/bash
# rule.txt, step 2: the candidate, the shipped student, our robust and the released FACET on evaluation seeds 5 and 6
# (64 envs each; SEEDS="7 8" for others), in the same runs; then judge.py's seven targets on the means over the seeds
# (JUDGE="--walk-target calm" for the reading of the walk target, rule_fresh78.txt).
# Usage: [SEEDS="5 6"] [JUDGE=...] bash docs/results/go2/student_act1_accel/fresh.sh CANDIDATE.pt OUT_DIR
set -euo pipefail
candidate=$1 out=$2
R=${REFERENCE_POLICIES:-../shared/reference_policies}
facet=(--policy "candidate=$candidate" --policy "shipped=checkpoints/go2/facet_student.pt")
all=("${facet[@]}" --policy "robust=checkpoints/go2/robust.pt" --policy "FACET (released)=$R/facet_go2.onnx")
seeds=(${SEEDS:-5 6}) outs=()
for s in "${seeds[@]}"; do
  o=$out/seed$s; outs+=($o)
  facet-trl eval walk "${all[@]}" --seed $s --out $o/forces
  facet-trl eval walk "${all[@]}" --seed $s --set forces=false --set seconds=10 --out $o/no_forces
  facet-trl eval impulse "${all[@]}" --seed $s --out $o
  facet-trl eval wall "${all[@]}" --seed $s --out $o
  facet-trl eval compliance "${facet[@]}" --seed $s --out $o
  facet-trl eval impedance-id "${facet[@]}" --seed $s --out $o
done
python docs/results/go2/student_act1_accel/judge.py ${JUDGE:-} "${outs[@]}" | tee $out/judge.csv
