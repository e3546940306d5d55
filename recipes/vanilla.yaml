# Velocity-tracking baseline without external forces.
base: robust
env:
  forces: {constant_prob: 0.0, impulse_prob: 0.0}
train: {iterations: 600}   # 19.7M frames
