# Ablation teacher: reference targets integrated open loop from the episode start.
base: facet_teacher
env: {reference: {start_times: open_loop}}
train: {iterations: 200}   # 6.6M frames: the reduced, equal budget of the ablation table (FACET: facet_teacher train.iterations=200)
