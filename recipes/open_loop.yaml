# Ablation teacher: reference targets integrated open loop from the episode start.
base: facet_teacher
env: {reference: {start_times: open_loop}}
train: {iterations: 500}
