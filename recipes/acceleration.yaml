# Ablation teacher: the smoothed targets plus a reward on the closed-loop acceleration target.
base: facet_teacher
env: {rewards: {extra_terms: {impedance_acc: 1.0}}}
train: {iterations: 200}   # 6.6M frames: the reduced, equal budget of the ablation table (FACET: facet_teacher train.iterations=200)
