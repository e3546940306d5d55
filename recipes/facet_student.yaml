# FACET stage 2: the student starts as a copy of the teacher's actor, reads the GRU
# estimator's latent instead of the privileged one, and is fine-tuned with PPO; the
# normalisers are frozen and the estimator keeps learning. Needs the teacher's checkpoint.
#
# Deviations from the authors' stage 2 (measured on the shipped teacher, docs/results/go2.md):
# the estimator also reads the command (the latent holds the reference model's targets, which
# the proprioceptive history alone cannot tell), so it is a new one; it regresses the latent
# plus the frozen teacher actor's action error; and the run starts with 100 estimator-only
# iterations (the authors' optional adapt phase), the first 40 on the teacher's rollouts.
base: facet_teacher
stage: student
env:
  forces: {curriculum_steps: 0}   # the teacher already ramped the force events in: full rates from the start
model:
  estimator: {history_keys: [policy, command]}
ppo:
  lr: 3.0e-5   # adaptive-KL starts here: the teacher's rate ended in 1e-5..8e-5; 5e-4 would undo the copied actor
estimator_training: {epochs: 2, minibatches: 4, action_weight: 1.0, adapt_iterations: 100, teacher_rollout_iterations: 40}
train:
  iterations: 250           # 100 adapt + 150 PPO = 8.2M frames (the shipped student)
  teacher_checkpoint: runs/facet_teacher/checkpoints/final.pt
