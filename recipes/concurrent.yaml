# Concurrent-estimation baseline (paper §6): one stage; the GRU estimator regresses the
# external wrench and the reference targets explicitly and the actor reads its estimate.
base: facet_teacher
stage: concurrent
env:
  observations:
    groups:
      policy: [gravity, joint_pos, joint_vel, actions]
      priv: [base_lin_vel_b, base_lin_acc_b, base_ang_vel_b, feet_contact, joint_torque, reference_targets]
      ext: [ext_wrench]
      targets: [ext_wrench, reference_targets]
model:
  estimator: {targets: [targets]}
train: {iterations: 200}   # 6.6M frames: the reduced, equal budget of the ablation table (FACET: facet_teacher train.iterations=200)
