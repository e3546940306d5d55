# The student's estimator fine-tuned offline on walls met at speed, distilled to its own estimate elsewhere
# (facet_trl/training/scenario_finetune.py; `facet-trl finetune facet_student_wall`). The values of the offline
# diagnostic that read the wall one control step after the privileged latent instead of three
# (docs/results/go2/wall_timecourse/rule_distill.txt). The walls are the evaluation's kind (700 N/m, 4 N.s/m)
# at other distances, speeds, gains and masses; the rollout seeds (walls 1000 s + j, force events 100 s + i for s in
# `seeds`) are none of the evaluation seeds the docs use (0-12). The student is named on the command line:
# `facet-trl finetune facet_student_wall student=runs/R/checkpoints/final.pt`.
out: runs/student_wall_finetune/facet_student.pt
seeds: [10, 11]
walls:
  per_seed: 16
  speed: [1.0, 1.5]
  kp: [4.0, 32.0]
  masses: [1.0, 2.0, 4.0]
  distance: [0.5, 2.5]
force_events_per_seed: 16   # under the student's own training force events and random commands
num_envs: 64
seconds: 5.0
distill: true
epochs: 20
lr: 1.0e-4
action_weight: 10.0
minibatch: 64
seed: 0
