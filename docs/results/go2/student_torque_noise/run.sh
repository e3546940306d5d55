#!/bin/bash
# rule.txt: the run (~6 min on 2 cores), seed 2 (~11 min) and the probe (~1.5 min). Usage: bash run.sh OUT_DIR
set -euo pipefail
out=$1
facet-trl train --resume runs/student_roa_torque240_anchor100 \
    --checkpoint runs/student_roa_torque240_anchor100/checkpoints/iter_000020.pt --branch runs/student_torque_noise01 \
    estimator_training.frozen=false estimator_training.adapt_iterations=60 train.iterations=60 \
    train.checkpoint_every=10 train.keep_checkpoints=true "env.observations.term_noise={torque: 0.1}"
EXTRA="impedance-id wall" bash docs/results/go2/student_compliant/select.sh 2 "$out/seed2" \
    shipped=checkpoints/go2/facet_student.pt tn01_it40=runs/student_torque_noise01/checkpoints/iter_000040.pt \
    tn01_it60=runs/student_torque_noise01/checkpoints/iter_000060.pt
python docs/results/go2/latent_probe/probe.py --push 6,5 --push 11,5 --push 11,10 "$out/probe" \
    facet_student=checkpoints/go2/facet_student.pt tn01_it60=runs/student_torque_noise01/checkpoints/iter_000060.pt
