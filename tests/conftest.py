"""Shared test set-up: the offline Menagerie root and the authors' reference policies."""

import os
import pathlib

import pytest

SHARED = pathlib.Path(__file__).resolve().parents[1].parent / "shared"
MENAGERIE = SHARED / "menagerie"
REFERENCE_POLICIES = SHARED / "reference_policies"

if "MENAGERIE_ROOT" not in os.environ and MENAGERIE.is_dir():
    os.environ["MENAGERIE_ROOT"] = str(MENAGERIE)


def _menagerie_available() -> bool:
    root = os.environ.get("MENAGERIE_ROOT")
    return bool(root) and (pathlib.Path(root) / "unitree_go2").is_dir()


def pytest_addoption(parser):
    parser.addoption("--run-slow", action="store_true", help="also run the tests marked slow (minutes each)")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--run-slow"):
        return
    skip = pytest.mark.skip(reason="slow: run with --run-slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


requires_go2 = pytest.mark.skipif(
    not _menagerie_available(), reason="no Menagerie Go2 model: set MENAGERIE_ROOT (see README)"
)
requires_reference_policies = pytest.mark.skipif(
    not (REFERENCE_POLICIES / "facet_go2.onnx").is_file(), reason="../shared/reference_policies is absent"
)


# tiny training runs shared by the training, export and play tests
TINY = ["env.env.num_envs=8", "env.env.num_threads=1", "ppo.steps_per_env=4", "train.iterations=2",
        "train.checkpoint_every=1", "evaluation.steps=6", "evaluation.num_envs=2", "estimator_training.minibatches=2"]


# the student's phases shrunk to fit TINY's 2 iterations: one teacher-collected adapt iteration, then PPO
STUDENT_TINY = ["estimator_training.adapt_iterations=1", "estimator_training.teacher_rollout_iterations=1"]


def train_tiny(recipe, out_dir, *extra):
    from facet_trl.cli import main

    phases = STUDENT_TINY if recipe == "facet_student" else []
    assert main(["train", recipe, *TINY, *phases, f"train.out_dir={out_dir}", *extra]) == 0
    return pathlib.Path(out_dir) / recipe


@pytest.fixture(scope="session")
def teacher_run(tmp_path_factory):
    if not _menagerie_available():
        pytest.skip("no Menagerie Go2 model")
    return train_tiny("facet_teacher", tmp_path_factory.mktemp("teacher"))


@pytest.fixture(scope="session")
def student_run(tmp_path_factory, teacher_run):
    return train_tiny("facet_student", tmp_path_factory.mktemp("student"),
                      f"train.teacher_checkpoint={teacher_run / 'checkpoints' / 'final.pt'}")
