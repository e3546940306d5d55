#!/bin/bash
# The evaluation suite (docs/results/go2_eval.sh's experiments, seed 0, 64 envs) on the kept candidate alone, into
# OUT_DIR: its rows for go2.md's tables, the other policies' being unchanged. ~12 min on 2 cores.
# Usage: bash docs/results/go2/student_est_small_push/suite.sh OUT_DIR
set -euo pipefail
out=$1
p=(--policy "student_est_small_push_it60=checkpoints/go2/facet_student.pt")  # the kept iter_000060.pt, shipped 2026-12-25
facet-trl eval walk "${p[@]}" --out "$out"
facet-trl eval walk "${p[@]}" --set forces=false --set seconds=10 --out "$out/no_forces"
facet-trl eval impulse "${p[@]}" --out "$out"
facet-trl eval wall "${p[@]}" --out "$out"
facet-trl eval wall "${p[@]}" --set "velocities=[1.0,1.25,1.5,1.75]" --out "$out/wall_speed"
facet-trl eval compliance "${p[@]}" --out "$out"
facet-trl eval pull "${p[@]}" --out "$out"
facet-trl eval impedance-id "${p[@]}" --out "$out"
