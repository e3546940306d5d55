# FACET stage 2: the student starts as a copy of the teacher's actor and reads the GRU
# estimator's latent instead of the privileged one; the normalisers are frozen. Needs the
# teacher's checkpoint: the shipped student's is facet_teacher_contact (facet_teacher fine-tuned
# with the soft-contact termination; `facet-trl train facet_teacher_contact`).
#
# Deviations from the authors' stage 2 (measured, docs/results/go2.md "Stage 2"):
# - the estimator also reads the command (the latent holds the reference model's targets, which
#   the proprioceptive history alone cannot tell), so it is a new one; it regresses the latent
#   plus the frozen teacher actor's action error (DAgger on the student's own rollouts);
# - its rollouts draw the command modes (position, velocity, compliant) with (0.3, 0.4, 0.3) instead of
#   the teacher's (0.4, 0.5, 0.1): on the teacher's mix the estimator underrated sustained pushes and the
#   student moved at 0.38 x F/Kd under a constant push with Kp = 0 (0.75 x with this mix and a checkpoint
#   chosen for compliance; the two are not separated);
# - the run is the authors' optional adapt phase only: 220 estimator-only iterations (4 epochs
#   per batch), the first 40 on the teacher's rollouts, and no PPO fine-tuning. The PPO phases
#   we measured slowed the student (1.05 -> 0.74 m/s at a 1.0 m/s command in 40 iterations) or,
#   from this student with no entropy bonus, kept its speed and made it stiffer (impedance-id Kp
#   +46 ... +48 % at Kp 32 with ppo.contact_discount=true, more without; go2.md "PPO fine-tuning").
#   The length was chosen on a held-out evaluation seed among 160..240 iterations (go2.md);
# - the estimator trains on the last 8 batches (estimator_training.aggregate): on the newest batch alone the
#   checkpoints 20 iterations apart swung in speed, compliance and stiffness more than two training seeds differ.
#   For PPO fine-tuning after the adapt phase: train.iterations > estimator_training.adapt_iterations.
base: facet_teacher
stage: student
env:
  forces: {curriculum_steps: 0}   # the teacher already ramped the force events in: full rates from the start
  command: {mode_probs: [0.3, 0.4, 0.3]}   # three times the teacher's share of compliant-mode commands
model:
  estimator: {history_keys: [policy, command]}
ppo:
  lr: 3.0e-5   # for a PPO phase: adaptive-KL starts here (the teacher's rate ended near 1e-5..8e-5)
# aggregate: the estimator trains on the last 8 batches (DAgger's aggregation over a window), not the newest alone
estimator_training: {epochs: 4, minibatches: 4, action_weight: 1.0, adapt_iterations: 220, teacher_rollout_iterations: 40,
                     aggregate: 8}
train:
  iterations: 220           # 7.2M frames (the shipped student: iteration 220 of a 240-iteration run)
  teacher_checkpoint: runs/facet_teacher_contact/checkpoints/final.pt
