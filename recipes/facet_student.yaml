# FACET stage 2: the student starts as a copy of the teacher's actor, reads the GRU
# estimator's latent instead of the privileged one, and is fine-tuned with PPO; the
# normalisers are frozen and the estimator keeps learning. Needs the teacher's checkpoint.
base: facet_teacher
stage: student
train:
  iterations: 400           # 13M frames
  teacher_checkpoint: runs/facet_teacher/checkpoints/final.pt
