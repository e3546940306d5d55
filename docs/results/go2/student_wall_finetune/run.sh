#!/bin/bash
# rule.txt: the recipe step, then its seed-2 check and the fresh seeds 9/10 (about an hour on 2 cores).
set -euo pipefail
d=docs/results/go2/student_wall_finetune c=runs/student_wall_finetune/facet_student.pt
cp docs/results/go2/student_est_small_push/iter_000060.pt runs/student_wall_finetune_base.pt  # the student shipped when this ran (checkpoints/go2/facet_student.pt then)
facet-trl finetune facet_student_wall student=runs/student_wall_finetune_base.pt
sweep() {  # SEED OUT
  facet-trl eval wall --policy shipped=docs/results/go2/student_est_small_push/iter_000060.pt --policy wall_finetune=$c \
    --policy robust=checkpoints/go2/robust.pt --set "velocities=[1.0,1.25,1.5,1.75]" --seed $1 --out $2
  python docs/results/go2/wall_speed/matched.py $2/wall/wall.csv
}
sweep 2 $d/seed2/wall_speed
EXTRA=impedance-id bash docs/results/go2/student_compliant/select.sh 2 $d/seed2 shipped=docs/results/go2/student_est_small_push/iter_000060.pt wall_finetune=$c
python docs/results/go2/student_est_wall/table.py $d/seed2
SEEDS="9 10" JUDGE="--walk-target calm" bash docs/results/go2/student_act1_accel/fresh.sh $c $d/fresh_seeds910
sweep 9 $d/fresh_seeds910/wall_speed_seed9
sweep 10 $d/fresh_seeds910/wall_speed_seed10
