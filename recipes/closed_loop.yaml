# Ablation teacher: reference targets restarted from the robot's state every step.
base: facet_teacher
env: {reference: {start_times: closed_loop}}
train: {iterations: 200}   # 6.6M frames: the reduced, equal budget of the ablation table (FACET: facet_teacher train.iterations=200)
