#!/bin/bash
# Evaluates checkpoints of run student_ema for its rule (rule.txt): walk with and without force events, compliance
# and impedance-id (64 envs), on one evaluation seed; then tabulate them with table.py.
# Usage: bash docs/results/go2/student_ema/select.sh SEED OUT_DIR ITERATION [ITERATION ...]
#        (ITERATION: a number, for runs/student_ema/checkpoints/iter_NNNNNN.pt, or LABEL=PATH)
set -euo pipefail
seed=$1 out=$2; shift 2
policies=()
for it in "$@"; do
  case $it in
    *=*) policies+=(--policy "$it") ;;
    *)   policies+=(--policy "it$it=runs/student_ema/checkpoints/iter_$(printf %06d "$it").pt") ;;
  esac
done
facet-trl eval walk "${policies[@]}" --seed "$seed" --out "$out/forces"
facet-trl eval walk "${policies[@]}" --seed "$seed" --set forces=false --set seconds=10 --out "$out/no_forces"
facet-trl eval compliance "${policies[@]}" --seed "$seed" --out "$out"
facet-trl eval impedance-id "${policies[@]}" --seed "$seed" --out "$out"
