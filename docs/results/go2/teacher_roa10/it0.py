"""Writes a student run's iteration-0 checkpoint: the teacher's actor reading the teacher's estimator, before any
student update (what the rules call ``it0``). Builds the student trainer as ``facet-trl train`` would and saves.

    python docs/results/go2/teacher_roa10/it0.py RUN_DIR [--recipe RECIPE] OVERRIDE [...]
    (e.g. python .../it0.py runs/student_roa10_it0 train.teacher_checkpoint=runs/teacher_roa10/checkpoints/final.pt
     train.name=student_roa10_it0; writes RUN_DIR/checkpoints/iter_000000.pt; RECIPE defaults to facet_student)
"""

import argparse

from facet_trl.training.recipes import load_recipe
from facet_trl.training.trainer import Trainer

parser = argparse.ArgumentParser()
parser.add_argument("run_dir")
parser.add_argument("--recipe", default="facet_student")
parser.add_argument("overrides", nargs="*")
args = parser.parse_intermixed_args()
trainer = Trainer(load_recipe(args.recipe, args.overrides), args.run_dir)
try:
    trainer.save(keep=True)
finally:
    trainer.close()
