"""Opt-in (``pytest --run-slow``, about 4 minutes on 2 cores): the shipped student is reproducible from shipped files.

The manifest's stage-2 command, run on the shipped teacher ``facet_teacher_roa_torque.pt`` to the shipped iteration
(20), must give the shipped ``facet_student.pt`` to the bit (go2.md, "The teacher fine-tuned toward the
accelerometer-and-torque estimator"). A change that alters training numerics (a reward term, PPO, the env's
stepping, a dependency's kernels) fails it; that is its purpose, so such a change comes with a retrained student or a
note of why it differs.
"""

import pathlib

import pytest
import torch
from conftest import requires_go2

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "checkpoints" / "go2"
RECIPE = ROOT / "docs" / "results" / "go2" / "student_act1_torque" / "recipe.yaml"
STAGE2 = ["ppo.teacher_action_weight=100", "estimator_training.frozen=true", "train.compile=true",
          "estimator_training.adapt_iterations=0", "estimator_training.teacher_rollout_iterations=0",
          "train.iterations=20", "ppo.contact_discount=true", "ppo.entropy_coef=0.0"]


@pytest.mark.slow
@requires_go2
def test_shipped_student_is_its_command_on_the_shipped_teacher(tmp_path):
    from facet_trl.cli import main
    from facet_trl.training.checkpoint import load_checkpoint

    teacher = SHIPPED / "facet_teacher_roa_torque.pt"
    assert main(["train", str(RECIPE), "train.name=repro", f"train.out_dir={tmp_path}",
                 f"train.teacher_checkpoint={teacher}", *STAGE2]) == 0
    trained = load_checkpoint(tmp_path / "repro" / "checkpoints" / "final.pt")["modules"]
    shipped = load_checkpoint(SHIPPED / "facet_student.pt")["modules"]
    assert trained.keys() == shipped.keys()
    for name, state in shipped.items():
        for key, value in state.items():
            assert torch.equal(trained[name][key], value), f"{name}.{key} differs from the shipped student's"
