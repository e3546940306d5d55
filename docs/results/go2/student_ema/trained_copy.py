"""A diagnostic, not a policy choice: a checkpoint of run student_ema whose estimator is the optimiser's trained copy
(``estimator_trained``) instead of the moving average the run rolled out, to tell the average's effect from the run's.

    python docs/results/go2/student_ema/trained_copy.py runs/student_ema/checkpoints/iter_000240.pt OUT.pt
"""

import sys

import torch

source, target = sys.argv[1:]
checkpoint = torch.load(source, map_location="cpu", weights_only=False)
average, trained = checkpoint["modules"]["estimator"], checkpoint["estimator_trained"]
assert average.keys() == trained.keys(), set(average) ^ set(trained)
floats = [k for k in trained if trained[k].is_floating_point() and "normalizer" not in k]
difference = sum((average[k] - trained[k]).norm() ** 2 for k in floats) ** 0.5
change = difference / sum(trained[k].norm() ** 2 for k in floats) ** 0.5
print(f"weights |average - trained| / |trained| = {change:.4f}")
checkpoint["modules"]["estimator"] = trained
torch.save(checkpoint, target)
