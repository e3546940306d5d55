#!/bin/bash
# Evaluates checkpoints of run student_compliant for its rule (rule.txt): walk with and without force events and
# compliance (64 envs), on one evaluation seed; then tabulates them with table.py.
# Usage: bash docs/results/go2/student_compliant/select.sh SEED OUT_DIR ITERATION [ITERATION ...]
#        (ITERATION: a number, for runs/$RUN/checkpoints/iter_NNNNNN.pt, or LABEL=PATH)
# RUN (default student_compliant) names another run; EXTRA adds experiments (e.g. EXTRA=impedance-id).
set -euo pipefail
seed=$1 out=$2; shift 2
run=${RUN:-student_compliant}
policies=()
for it in "$@"; do
  case $it in
    *=*) policies+=(--policy "$it") ;;
    *)   policies+=(--policy "it$it=runs/$run/checkpoints/iter_$(printf %06d "$it").pt") ;;
  esac
done
facet-trl eval walk "${policies[@]}" --seed "$seed" --out "$out/forces"
facet-trl eval walk "${policies[@]}" --seed "$seed" --set forces=false --set seconds=10 --out "$out/no_forces"
facet-trl eval compliance "${policies[@]}" --seed "$seed" --out "$out"
for e in ${EXTRA:-}; do
  facet-trl eval "$e" "${policies[@]}" --seed "$seed" --out "$out"
done
