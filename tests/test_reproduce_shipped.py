"""Opt-in (``pytest --run-slow``, about 4 minutes on 2 cores): the shipped student is reproducible from shipped files.

The manifest's stage-2 command, run on the shipped teacher ``facet_teacher_roa_torque.pt`` to the shipped iteration
(20), must give the shipped ``facet_student.pt`` to the bit (go2.md, "The teacher fine-tuned toward the
accelerometer-and-torque estimator"). A change that alters training numerics (a reward term, PPO, the env's
stepping, a dependency's kernels) fails it; that is its purpose, so such a change comes with a retrained student or a
note of why it differs.

"To the bit" holds on the CPU kind the student was trained on: torch's kernels (MKL's products, the compiled
networks' vector code) round differently on other vector units. On a 2-core AMD EPYC with AVX-512 (2026-12-25) the
same command gave actor weights up to 0.004 off (the critic's 0.007) after 20 iterations, and forcing AVX2 kernels there
(``ATEN_CPU_CAPABILITY=avx2 MKL_CBWR=AVX2``) did not make them equal; a small numerics change would hide in a
tolerance that admits that, so the test skips, naming the CPU capability, where torch does not dispatch to the one
the student was trained with (``AVX2``).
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


TRAINED_ON = "AVX2"  # get_cpu_capability() of the 2-core AMD EPYCs without AVX-512 that trained and reproduced it


@pytest.mark.slow
@requires_go2
@pytest.mark.skipif(torch.backends.cpu.get_cpu_capability() != TRAINED_ON,
                    reason=f"bit-exact only where torch dispatches to {TRAINED_ON} kernels, as on the machine that "
                           f"trained the shipped student (here: {torch.backends.cpu.get_cpu_capability()})")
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
