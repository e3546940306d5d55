# FACET stage 1 (paper §4.3): privileged teacher + GRU history estimator, Go2, flat ground.
# Deviations from the authors' run (4096 envs, 150M+ frames on a GPU): 1024 envs and a
# 2-core CPU budget; everything else follows reference facts §5.
stage: teacher
seed: 0
env:
  task: facet
  env:
    num_envs: 1024
    randomization: {enabled: true}
  forces: {curriculum_steps: 8000000}   # force-event rates ramp up over the first 8M frames
  # the authors' reference limits (reference facts §1): reference speed clamped to 2.4 m/s, external force
  # log-saturated at 120 N before it enters the reference (the teacher shipped until 2026-12-15 had neither)
  reference: {max_speed: 2.4, force_saturation: 120.0}
  rewards: {clip_min: 0.0}              # per-step reward clipped at 0 (legged_gym): falling early never pays
model:
  # ELU instead of the authors' Mish: Mish's forward and backward took 44 % of the PPO update on 2 CPU cores
  actor: {hidden: [256, 256, 256], activation: elu}
  critic: {hidden: [512, 256, 256], activation: elu}
  estimator:
    encoder: {hidden: [256], activation: elu}
    features: {hidden: [128], activation: elu}
ppo:
  steps_per_env: 32
  epochs: 4
  minibatches: 4
  lr: 5.0e-4
  lr_schedule: adaptive_kl  # a fixed 5e-4 overshoots the KL at 1024 envs (KL 0.09, clip fraction 0.65 in iteration 1)
  entropy_coef: 0.004
  entropy_coef_final: 0.0
# one epoch in two minibatches (the authors: 2 x 4): the GRU's BPTT is a third of an iteration otherwise
estimator_training: {lr: 5.0e-4, epochs: 1, minibatches: 2}
train:
  iterations: 1000          # 32.8M frames (the shipped teacher)
  # about 1.5x faster (README, "Training throughput"); the shipped teacher was trained with them (its
  # manifest command), off by default: bf16 products need AVX512-BF16/AMX, compiling needs a C++ compiler:
  # train.fp32_matmul=bf16 ppo.bf16=true train.compile=true estimator_training.every=2
  checkpoint_every: 25
evaluation: {steps: 500, num_envs: 64, velocity: 1.0}
