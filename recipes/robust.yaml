# Velocity-tracking baseline trained with the same random external forces as FACET.
# One asymmetric stage: the actor reads the velocity command (`command_vel`, the released
# velocity policies' 16-d input: base-frame target velocity, yaw error, oscillator) and the
# proprioceptive history, the critic the privileged groups too.
base: facet_teacher
stage: ppo
env:
  task: velocity
  command: {mode_probs: [0.0, 1.0, 0.0]}
model:
  actor_keys: [command_vel, policy]
  critic_keys: [command_vel, policy, priv, ext]
train: {iterations: 900}   # 29.5M frames
