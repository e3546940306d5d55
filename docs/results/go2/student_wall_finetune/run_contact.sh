#!/bin/bash
# rule_contact.txt: the fine-tune from the contact on, then the fresh seeds 11/12 (about 55 min on 2 cores).
set -euo pipefail  # shipped: the student shipped when this ran, kept at docs/results/go2/student_est_small_push/iter_000060.pt
d=docs/results/go2/student_wall_finetune c=runs/student_wall_contact/facet_student.pt
facet-trl finetune facet_student_wall student=docs/results/go2/student_est_small_push/iter_000060.pt wall_target=contact out=$c
SEEDS="11 12" JUDGE="--walk-target calm" bash docs/results/go2/student_act1_accel/fresh.sh $c $d/contact_seeds1112
for s in 11 12; do
  o=$d/contact_seeds1112/wall_speed_seed$s
  facet-trl eval wall --policy shipped=docs/results/go2/student_est_small_push/iter_000060.pt --policy wall_contact=$c \
    --policy robust=checkpoints/go2/robust.pt --set "velocities=[1.0,1.25,1.5,1.75]" --seed $s --out $o
  python docs/results/go2/wall_speed/matched.py $o/wall/wall.csv
done
