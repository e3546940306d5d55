#!/bin/bash
# The evaluation suite on our shipped Go2 policies and the authors' released ones (docs/results/go2.md).
# Same env, 64 envs, seed 0, training randomisation; writes docs/results/go2/EXPERIMENT/.
# Usage: bash docs/results/go2_eval.sh [EXPERIMENT ...]   (default: all)
# The ablation runs are not shipped (5 × 6 MB): they are read from $ABLATION_RUNS/NAME/checkpoints/final.pt
# (default runs/, where `facet-trl train open_loop train.iterations=100` etc. put them; see go2.md).
set -euo pipefail
cd "$(dirname "$0")/../.."
S=checkpoints/go2
R=${REFERENCE_POLICIES:-../shared/reference_policies}
OUT=docs/results/go2
ours=() ; facet=()
for name in facet_student robust vanilla; do
  [ -f $S/$name.pt ] && ours+=(--policy "$name=$S/$name.pt")
done
[ -f $S/facet_student.pt ] && facet+=(--policy "facet_student=$S/facet_student.pt")
released=(--policy "FACET (released)=$R/facet_go2.onnx" --policy "robust (released)=$R/robust_go2.onnx"
          --policy "vanilla (released)=$R/vanilla_go2.onnx")
facet+=(--policy "FACET (released)=$R/facet_go2.onnx")
A=${ABLATION_RUNS:-runs}
ablation=()
for name in ablation_facet open_loop closed_loop acceleration concurrent; do
  [ -f $A/$name/checkpoints/final.pt ] && ablation+=(--policy "$name=$A/$name/checkpoints/final.pt")
done
reference="facet_teacher (1000 its)"; [ -f $A/ablation_facet/checkpoints/final.pt ] && reference=ablation_facet
ablation+=(--policy "facet_teacher (1000 its)=$S/facet_teacher.pt" --policy "facet_student=$S/facet_student.pt")
experiments=("$@"); [ ${#experiments[@]} -eq 0 ] && experiments=(walk walk-no-forces impulse wall wall-speed compliance pull impedance-id ablation)
for e in "${experiments[@]}"; do
  case $e in
    walk)            facet-trl eval walk "${ours[@]}" "${released[@]}" --out $OUT ;;
    walk-no-forces)  facet-trl eval walk "${ours[@]}" "${released[@]}" --set forces=false --set seconds=10 --out $OUT/no_forces ;;
    impulse|wall)    facet-trl eval $e "${ours[@]}" "${released[@]}" --out $OUT ;;
    wall-speed)      facet-trl eval wall "${facet[@]}" --policy "robust=$S/robust.pt" --policy "robust (released)=$R/robust_go2.onnx" \
                       --set "velocities=[1.0,1.25,1.5,1.75]" --out $OUT/wall_speed
                     python docs/results/go2/wall_speed/matched.py $OUT/wall_speed/wall/wall.csv
                     python docs/results/go2/wall_speed/bounds.py $OUT/wall_speed/wall/wall.csv ;;
    compliance|pull|impedance-id) facet-trl eval $e "${facet[@]}" --out $OUT ;;
    ablation)        facet-trl eval ablation "${ablation[@]}" --reference "$reference" --out $OUT ;;
    *) echo "unknown experiment $e" >&2; exit 2 ;;
  esac
done
