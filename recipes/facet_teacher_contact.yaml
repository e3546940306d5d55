# FACET stage 1, continued: the shipped teacher fine-tuned with the authors' soft-contact termination
# (reference facts §3.1; ppo.contact_discount: each step's discount times exp(-n/9) for n of Go2's 9
# watched bodies on the ground). 250 iterations (8.2M frames, 53 min on 2 cores) from the shipped
# teacher's networks; docs/results/go2.md, "Soft-contact termination".
# From scratch (train.init_checkpoint=null, the facet_teacher settings) it is untried.
base: facet_teacher
env:
  forces: {curriculum_steps: 0}   # the teacher already ramped the force events in: full rates from the start
ppo:
  contact_discount: true
  lr: 1.0e-4          # adaptive-KL starts here (the teacher's rate ended near 1e-5..8e-5)
  entropy_coef: 0.0   # where the teacher's schedule ended
estimator_training: {every: 2}
train:
  iterations: 250
  init_checkpoint: checkpoints/go2/facet_teacher.pt
  keep_checkpoints: true
