# Ablation teacher: reference targets restarted from the robot's state every step.
base: facet_teacher
env: {reference: {start_times: closed_loop}}
train: {iterations: 500}
