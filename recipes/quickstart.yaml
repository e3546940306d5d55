# A small FACET teacher trained and checked end to end in about 11 minutes on 2 CPU cores
# (the README's main job). Smaller networks and batch than facet_teacher; the same env.
base: facet_teacher
env:
  env: {num_envs: 512}
model:
  actor: {hidden: [128, 128]}
  critic: {hidden: [256, 128]}
ppo: {steps_per_env: 24}
train:
  iterations: 250           # 3.1M frames
  checkpoint_every: 25
evaluation: {steps: 250, num_envs: 32, velocity: 1.0}
