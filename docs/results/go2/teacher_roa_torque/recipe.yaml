# The ROA teacher's fine-tune (facet_teacher_roa, the act1 weights: docs/results/go2_students.md, "A ten times smaller
# action term") toward the estimator of docs/results/go2/student_act1_torque/recipe.yaml: the estimator reads the
# accelerometer and the joint torques the motors apply too (groups `imu` and `motor`), so the teacher's latent is
# pulled toward what that estimator can tell.
base: facet_teacher_roa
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
