# Ablation teacher: the smoothed targets plus a reward on the closed-loop acceleration target.
base: facet_teacher
env: {rewards: {extra_terms: {impedance_acc: 1.0}}}
train: {iterations: 500}
