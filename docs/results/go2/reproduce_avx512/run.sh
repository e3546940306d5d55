#!/bin/bash
# The shipped student rebuilt from the README's command on this CPU (iteration 20, as runs/student_roa_torque240_anchor100
# with a checkpoint every 10 iterations; ~3.5 min), then evaluated on seed 2 without and with force events and under
# the Kp = 0 pushes (~3 min). Usage: bash docs/results/go2/reproduce_avx512/run.sh OUT_DIR
set -euo pipefail
out=$1
facet-trl train docs/results/go2/student_act1_torque/recipe.yaml train.name=student_roa_torque240_anchor100 \
    train.teacher_checkpoint=checkpoints/go2/facet_teacher_roa_torque.pt ppo.teacher_action_weight=100 \
    estimator_training.frozen=true estimator_training.adapt_iterations=0 estimator_training.teacher_rollout_iterations=0 \
    train.iterations=20 ppo.contact_discount=true ppo.entropy_coef=0.0 train.compile=true train.checkpoint_every=10 \
    train.keep_checkpoints=true
p=rebuilt_it20=runs/student_roa_torque240_anchor100/checkpoints/iter_000020.pt
facet-trl eval walk --policy "$p" --seed 2 --set forces=false --set seconds=10 --out "$out/no_forces"
facet-trl eval compliance --policy "$p" --seed 2 --out "$out"
facet-trl eval walk --policy "$p" --seed 2 --out "$out/forces"
