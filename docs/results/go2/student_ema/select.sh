#!/bin/bash
# Evaluates checkpoints of run student_ema for its rule (rule.txt): student_compliant's select.sh (walk with and
# without force events, compliance; 64 envs) and impedance-id, on one evaluation seed; then tabulate them with table.py.
# Usage: bash docs/results/go2/student_ema/select.sh SEED OUT_DIR ITERATION [ITERATION ...]
#        (ITERATION: a number, for runs/student_ema/checkpoints/iter_NNNNNN.pt, or LABEL=PATH)
RUN=student_ema EXTRA=impedance-id exec bash "$(dirname "$0")/../student_compliant/select.sh" "$@"
