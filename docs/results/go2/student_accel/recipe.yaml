# The shipped student's recipe with the base's linear acceleration (an IMU's accelerometer, 3-step history,
# noise 1.0 m/s^2) among its estimator's inputs: group `imu`, term `accel` (observation_groups.py).
base: facet_student
env:
  observations:
    groups:
      policy: [gravity, joint_pos, joint_vel, actions]
      priv: [base_lin_vel_b, base_lin_acc_b, base_ang_vel_b, feet_contact, joint_torque, reference_targets]
      ext: [ext_wrench]
      imu: [accel]
model:
  estimator: {history_keys: [policy, command, imu]}
