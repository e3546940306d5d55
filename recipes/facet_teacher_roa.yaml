# FACET stage 1, continued: facet_teacher_contact fine-tuned with regularised online adaptation (ROA, Fu et al.
# 2022; not in the paper): PPO's loss also pulls the privileged encoder's latent toward the estimator's detached
# estimate (ppo.latent_reg), so the teacher learns to act on what an estimator can tell from the history. The
# estimator reads policy + command (the student's inputs) and starts from a trained one (train.init_estimator: the
# shipped facet_teacher_roa's own, since the shipped student's reads more inputs; the shipped run started from the
# student shipped before it, git show 68d4689:checkpoints/go2/facet_student.pt); it keeps learning with the student's
# regression settings (latent MSE only: the teacher's actor changes, so no action term). The command modes are the
# student's (0.3, 0.4, 0.3). 200 iterations (6.6M frames, 26 min on 2 cores with the speed options);
# docs/results/go2_students.md, "Regularised online adaptation". The students shipped since 2026-12-20 descend from this
# teacher (facet_teacher_roa_act1, then facet_teacher_roa_torque, are its fine-tunes).
base: facet_teacher_contact
env:
  command: {mode_probs: [0.3, 0.4, 0.3]}
model:
  estimator: {history_keys: [policy, command]}
ppo:
  latent_reg: 2.5
  latent_reg_ramp: 0.2
estimator_training: {epochs: 4, minibatches: 4, every: 1, aggregate: 8}
train:
  iterations: 200
  init_checkpoint: checkpoints/go2/facet_teacher_contact.pt
  init_estimator: checkpoints/go2/facet_teacher_roa.pt
  checkpoint_every: 25
  keep_checkpoints: true
