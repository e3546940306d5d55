# FACET stage 2: the student starts as a copy of the teacher's actor, reads the GRU
# estimator's latent instead of the privileged one, and is fine-tuned with PPO; the
# normalisers are frozen and the estimator keeps learning. Needs the teacher's checkpoint.
base: facet_teacher
stage: student
env:
  forces: {curriculum_steps: 0}   # the teacher already ramped the force events in: full rates from the start
ppo:
  lr: 3.0e-5   # adaptive-KL starts here: the teacher's rate ended in 1e-5..8e-5; 5e-4 would undo the copied actor
train:
  iterations: 250           # 8.2M frames (the shipped student)
  teacher_checkpoint: runs/facet_teacher/checkpoints/final.pt
