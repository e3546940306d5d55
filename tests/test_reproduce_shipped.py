"""Opt-in (``pytest --run-slow``, about 25 minutes on 2 cores): the shipped student is reproducible from shipped files.

The manifest's three-step command (the README's form of it) must give the shipped ``facet_student.pt`` to the bit
(go2_students.md, "The DAgger estimator trained under small constant pushes" and "The estimator fine-tuned on
recorded walls ..."): the anchored PPO on the shipped teacher ``facet_teacher_roa_torque.pt`` for 20 iterations,
then a branch from that run's iteration 20 where the estimator alone trains 40 iterations more under smaller
constant pushes, to iteration 60 (the previous student, kept at
``docs/results/go2/student_est_small_push/iter_000060.pt`` and checked here too), then ``facet-trl finetune
facet_student_wall wall_target=contact`` on it. A change that alters training numerics (a reward term, PPO, the
env's stepping, the fine-tune's recording, a dependency's kernels) fails it; that is its purpose, so such a change
comes with a retrained student or a note of why it differs.

"To the bit" holds on the CPU kind the student was trained on: torch's kernels (MKL's products, the compiled
networks' vector code) round differently on other vector units. The first step rebuilt on a 2-core AMD EPYC with
AVX-512 (2026-12-25) gave actor weights up to 0.004 off (the critic's 0.007) from the same step trained on one with
AVX2 only, and forcing AVX2 kernels (``ATEN_CPU_CAPABILITY=avx2 MKL_CBWR=AVX2``) did not make them equal; a small
numerics change would hide in a tolerance that admits that, so the test skips, naming the CPU capability, where torch
does not dispatch to the one the student was trained with (``AVX512``).
"""

import pathlib

import pytest
import torch
from conftest import requires_go2

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "checkpoints" / "go2"
STEP2 = ROOT / "docs" / "results" / "go2" / "student_est_small_push" / "iter_000060.pt"
RECIPE = ROOT / "docs" / "results" / "go2" / "student_act1_torque" / "recipe.yaml"
ANCHORED = ["ppo.teacher_action_weight=100", "estimator_training.frozen=true", "train.compile=true",
            "estimator_training.adapt_iterations=0", "estimator_training.teacher_rollout_iterations=0",
            "train.iterations=20", "ppo.contact_discount=true", "ppo.entropy_coef=0.0"]
ESTIMATOR = ["estimator_training.frozen=false", "estimator_training.adapt_iterations=60", "train.iterations=60",
             "estimator_training.action_weight=10.0", "estimator_training.lr=1.0e-4",
             "env.forces.constant_scale=[15.0, 15.0, 5.0]"]


TRAINED_ON = "AVX512"  # get_cpu_capability() of the 2-core AMD EPYC with AVX-512 that trained it (2026-12-25)


@pytest.mark.slow
@requires_go2
@pytest.mark.skipif(torch.backends.cpu.get_cpu_capability() != TRAINED_ON,
                    reason=f"bit-exact only where torch dispatches to {TRAINED_ON} kernels, as on the machine that "
                           f"trained the shipped student (here: {torch.backends.cpu.get_cpu_capability()})")
def test_shipped_student_is_its_command_on_the_shipped_teacher(tmp_path):
    from facet_trl.cli import main
    from facet_trl.training.checkpoint import load_checkpoint

    teacher = SHIPPED / "facet_teacher_roa_torque.pt"
    anchored = tmp_path / "anchored"
    assert main(["train", str(RECIPE), "train.name=anchored", f"train.out_dir={tmp_path}",
                 f"train.teacher_checkpoint={teacher}", *ANCHORED]) == 0
    assert main(["train", "--resume", str(anchored), "--branch", str(tmp_path / "estimator"), *ESTIMATOR]) == 0
    step2 = tmp_path / "estimator" / "checkpoints" / "final.pt"
    _assert_same_weights(load_checkpoint(step2), load_checkpoint(STEP2), "the previous student (step 2)")
    out = tmp_path / "finetuned.pt"
    assert main(["finetune", "facet_student_wall", f"student={step2}", "wall_target=contact", f"out={out}"]) == 0
    _assert_same_weights(load_checkpoint(out), load_checkpoint(SHIPPED / "facet_student.pt"), "the shipped student")


def _assert_same_weights(trained: dict, expected: dict, what: str) -> None:
    assert trained["iteration"] == expected["iteration"] == 60
    assert trained["modules"].keys() == expected["modules"].keys()
    for name, state in expected["modules"].items():
        for key, value in state.items():
            assert torch.equal(trained["modules"][name][key], value), f"{name}.{key} differs from {what}'s"
