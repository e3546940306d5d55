# Velocity-tracking baseline trained with the same random external forces as FACET.
# One asymmetric stage: the actor reads the velocity command (`command_vel`, the released
# velocity policies' 16-d input: base-frame target velocity, yaw error, oscillator), the
# proprioceptive history and the true base velocity (`vel`); the critic the privileged groups.
#
# Deviation: the authors' velocity baselines estimate such state with a recurrent estimator
# (their ONNX carries `adapt_hx`); ours reads it from the simulator, so it runs in simulation
# only (eval/play; its ONNX needs `vel` as an input). The first run without it (actor on
# `command`) stood still after 29.5M frames (docs/results/go2.md).
base: facet_teacher
stage: ppo
env:
  task: velocity
  # Deviations of the velocity baselines, each added when a run stalled (docs/results/go2.md):
  # velocity targets along the command's target heading (FACET's point along world x whatever
  # the robot's yaw: sideways and backwards up to 1.5 m/s), the authors' Go2 config's
  # gait-oscillator reward (weight 1.0, not in the paper's Table 4) and the paper's quadratic
  # cost on the velocity error (its impedance_vel has one: the exponential alone saturates).
  command: {mode_probs: [0.0, 1.0, 0.0], velocity_direction: target_yaw}
  rewards: {extra_terms: {oscillator: 1.0, track_lin_vel_xy: {weight: 1.5, quadratic: 0.5}}}
  observations:
    groups:   # the default groups plus `vel`
      policy: [gravity, joint_pos, joint_vel, actions]
      priv: [base_lin_vel_b, base_lin_acc_b, base_ang_vel_b, feet_contact, joint_torque, reference_targets]
      ext: [ext_wrench]
      vel: [base_lin_vel_b, base_ang_vel_b]
model:
  actor_keys: [command_vel, policy, vel]
  critic_keys: [command_vel, policy, priv, ext]
train: {iterations: 1000}   # 32.8M frames
