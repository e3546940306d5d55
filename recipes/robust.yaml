# Velocity-tracking baseline trained with the same random external forces as FACET.
# One asymmetric stage: the actor reads the command and the proprioceptive history,
# the critic the privileged groups too.
base: facet_teacher
stage: ppo
env:
  task: velocity
  command: {mode_probs: [0.0, 1.0, 0.0]}
train: {iterations: 900}   # 29.5M frames
