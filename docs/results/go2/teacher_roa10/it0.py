"""Writes a student run's iteration-0 checkpoint: the teacher's actor reading the teacher's estimator, before any
student update (what the rules call ``it0``). Builds the student trainer as ``facet-trl train`` would and saves.

    python docs/results/go2/teacher_roa10/it0.py RUN_DIR RECIPE_OVERRIDE [...]
    (e.g. python .../it0.py runs/student_roa10_it0 train.teacher_checkpoint=runs/teacher_roa10/checkpoints/final.pt
     train.name=student_roa10_it0; writes RUN_DIR/checkpoints/iter_000000.pt)
"""

import sys

from facet_trl.training.recipes import load_recipe
from facet_trl.training.trainer import Trainer

run_dir, overrides = sys.argv[1], sys.argv[2:]
trainer = Trainer(load_recipe("facet_student", overrides), run_dir)
try:
    trainer.save(keep=True)
finally:
    trainer.close()
