# FACET stage 2: the student starts as a copy of the teacher's actor and reads the GRU estimator's latent instead of
# the privileged one; the normalisers are frozen; PPO fine-tunes it (the paper's stage 2) while the estimator keeps
# learning. Needs the teacher's checkpoint: facet_teacher_roa (facet_teacher_contact fine-tuned with ROA's latent
# regulariser, its estimator trained alongside; `facet-trl train facet_teacher_roa`). These values gave the student
# shipped 2026-12-20 to 2026-12-23; the one shipped on 2026-12-23 until the evening adds `ppo.teacher_action_weight=100
# estimator_training.frozen=true train.iterations=30` on facet_teacher_roa_act1 (that teacher fine-tuned 60 iterations
# more with `ppo.latent_reg=10 ppo.action_reg=1`; go2_students.md, "A ten times smaller action term"); the one shipped since is
# the same on facet_teacher_roa_torque with train.iterations=20 and the estimator's accelerometer and torque inputs
# (docs/results/go2/student_act1_torque/recipe.yaml, based on this one; every command: checkpoints/go2/manifest.json).
#
# Deviations from the authors' stage 2 (measured, docs/results/go2.md "Stage 2"):
# - the estimator also reads the command (the latent holds the reference model's targets, which the
#   proprioceptive history alone cannot tell); it is the ROA teacher's, which reads the same inputs (a teacher
#   whose estimator reads other inputs gets a new one, which needs an estimator-only phase first:
#   estimator_training.adapt_iterations, the first teacher_rollout_iterations of it on the teacher's rollouts);
#   it regresses the latent plus the frozen teacher actor's action error;
# - its rollouts draw the command modes (position, velocity, compliant) with (0.3, 0.4, 0.3) instead of
#   the teacher's (0.4, 0.5, 0.1), as the ROA teacher's fine-tune did;
# - PPO with the authors' soft-contact termination (ppo.contact_discount) and no entropy bonus, 40 iterations
#   (1.3M frames against the authors' 50M): the student shipped 2026-12-20 to 2026-12-23 is iteration 40 of a
#   60-iteration run, chosen on a held-out evaluation seed (go2_students.md, "Regularised online adaptation").
#   Estimator-only students of this teacher (DAgger, no PPO: the recipe before 2026-12-20) swung by 0.4 m/s and a
#   factor two in stiffness between checkpoints;
# - the estimator trains on the last 8 batches (estimator_training.aggregate), not the newest alone.
base: facet_teacher
stage: student
env:
  forces: {curriculum_steps: 0}   # the teacher already ramped the force events in: full rates from the start
  command: {mode_probs: [0.3, 0.4, 0.3]}   # three times the teacher's share of compliant-mode commands
model:
  estimator: {history_keys: [policy, command]}
ppo:
  lr: 3.0e-5   # adaptive-KL starts here (the teacher's rate ended near 1e-5..8e-5)
  contact_discount: true
  entropy_coef: 0.0
estimator_training: {epochs: 4, minibatches: 4, action_weight: 1.0, adapt_iterations: 0, teacher_rollout_iterations: 0,
                     aggregate: 8}
train:
  iterations: 40            # 1.3M frames (the student shipped 2026-12-20 to 2026-12-23: iteration 40 of 60)
  teacher_checkpoint: runs/facet_teacher_roa/checkpoints/final.pt
