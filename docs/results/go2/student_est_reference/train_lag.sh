#!/bin/bash
# The two runs of rule_lag.txt, one after the other (each ~6 min on 2 cores).
set -euo pipefail
for w in 03:0.3 1:1.0; do
  facet-trl train --resume runs/student_roa_torque240_anchor100 \
      --checkpoint runs/student_roa_torque240_anchor100/checkpoints/iter_000020.pt --branch "runs/student_est_lag${w%%:*}" \
      estimator_training.frozen=false estimator_training.adapt_iterations=60 train.iterations=60 \
      train.checkpoint_every=10 train.keep_checkpoints=true "estimator_training.reference_weight=${w#*:}" estimator_training.reference_quantity=lag
done
