# The accelerometer student's recipe (docs/results/go2/student_accel/recipe.yaml) with the joint torques the motors
# apply (a Go2's estimated motor torque, 3-step history, noise 0.5 N.m) among its estimator's inputs too: group
# `motor`, term `torque` (observation_groups.py).
base: facet_student
env:
  observations:
    groups:
      policy: [gravity, joint_pos, joint_vel, actions]
      priv: [base_lin_vel_b, base_lin_acc_b, base_ang_vel_b, feet_contact, joint_torque, reference_targets]
      ext: [ext_wrench]
      imu: [accel]
      motor: [torque]
model:
  estimator: {history_keys: [policy, command, imu, motor]}
