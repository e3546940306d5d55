"""A diagnostic checkpoint: the shipped teacher with the shipped student's actor, i.e. the student's actor (its MLP,
its input normaliser and its action std) reading the true privileged latent instead of its estimate. Evaluated
beside the teacher and the student, it splits the student's shortfall into what its 20 PPO iterations did to the
actor and what its estimate does. Not a policy to deploy (it reads the privileged groups).

    python docs/results/go2/student_actor_priv/swap.py TEACHER.pt STUDENT.pt OUT.pt
"""

import sys

from facet_trl.training.checkpoint import load_checkpoint, save_checkpoint

teacher_path, student_path, out = sys.argv[1:4]
teacher = load_checkpoint(teacher_path)
student = load_checkpoint(student_path)["modules"]["actor"]
actor = teacher["modules"]["actor"]
# the teacher's actor: module.0 = [encoder, MLP, scale]; the student's: module.0 = [MLP, scale] (it reads the estimate)
moved = {"module.0.module.0.": "module.0.module.1.", "module.0.module.1.": "module.0.module.2."}
for key, value in student.items():
    prefix = next((p for p in moved if key.startswith(p)), None)
    if prefix is None:
        raise SystemExit(f"{student_path}: {key} is not a student actor's key (not {' or '.join(moved)})")
    target = moved[prefix] + key[len(prefix):]
    if actor[target].shape != value.shape:
        raise SystemExit(f"{key} -> {target}: shapes differ ({tuple(value.shape)} vs {tuple(actor[target].shape)})")
    actor[target] = value
save_checkpoint(out, teacher)
