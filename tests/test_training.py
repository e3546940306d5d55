"""Recipes end to end on tiny batches: outputs, checkpoints, exact resume and bad input."""

import dataclasses
import logging
import math
import pathlib

import pandas as pd
import pytest
import torch
from conftest import STUDENT_TINY, TINY, requires_go2, train_tiny

from facet_trl.cli import main
from facet_trl.config import ConfigError
from facet_trl.facet_env import make_facet_env
from facet_trl.modules import actor_mean
from facet_trl.training import (
    CheckpointError,
    Trainer,
    TrainingStopped,
    load_agent_from,
    load_recipe,
)
from facet_trl.training.recipes import available_recipes
from facet_trl.training.teacher_anchor import TeacherAnchor

ALL_RECIPES = ["facet_teacher", "facet_teacher_contact", "facet_teacher_roa", "facet_student", "robust", "vanilla", "concurrent",
               "open_loop", "closed_loop", "acceleration", "quickstart"]
SHIPPED = pathlib.Path(__file__).resolve().parents[1] / "checkpoints" / "go2"
SHIPPED_TEACHER = SHIPPED / "facet_teacher.pt"


def test_every_recipe_is_shipped_and_valid():
    assert set(ALL_RECIPES) <= set(available_recipes())
    for name in ALL_RECIPES:
        load_recipe(name)
    # `facet-trl train facet_student` after `facet-trl train facet_teacher_roa` needs no override (README, "Training")
    teacher = load_recipe("facet_teacher_roa").train
    assert load_recipe("facet_student").train.teacher_checkpoint == f"{teacher.out_dir}/facet_teacher_roa/checkpoints/final.pt"


@requires_go2
@pytest.mark.parametrize("recipe", [r for r in ALL_RECIPES if r != "facet_teacher"])
def test_recipe_runs_two_iterations(recipe, tmp_path, teacher_run):
    extra = {"facet_student": [f"train.teacher_checkpoint={teacher_run / 'checkpoints' / 'final.pt'}"],
             "facet_teacher_contact": [f"train.init_checkpoint={SHIPPED_TEACHER}"],
             "facet_teacher_roa": [f"train.init_checkpoint={SHIPPED / 'facet_teacher_contact.pt'}",
                                   f"train.init_estimator={SHIPPED / 'facet_teacher_roa.pt'}"]}.get(recipe, [])
    run = train_tiny(recipe, tmp_path, *extra)
    _check_outputs(run, recipe)
    if recipe == "facet_student":  # initialised from the teacher, its normalisers frozen through the fine-tuning
        teacher = torch.load(teacher_run / "checkpoints" / "final.pt", weights_only=False)["modules"]
        student = torch.load(run / "checkpoints" / "final.pt", weights_only=False)["modules"]
        for key, value in teacher["critic"].items():
            if "normalizer" in key and not key.endswith("frozen"):
                assert torch.equal(value, student["critic"][key]), key
        actor_norm = [k for k in student["actor"] if k.endswith("normalizer.mean")]
        assert actor_norm and all(bool(student["actor"][k.replace("mean", "frozen")]) for k in actor_norm)
        # the recipe's estimator also reads the command: a new one, whose statistics were learned, not copied
        mean = next(k for k in student["estimator"] if k.endswith("normalizer.mean"))
        assert student["estimator"][mean].shape[0] > teacher["estimator"][mean].shape[0]
        assert not bool(student["estimator"][mean.replace("mean", "frozen")])


@requires_go2
def test_random_initial_episode_lengths_are_for_the_training_env_only(tmp_path, monkeypatch):
    """The collector's worlds start their first episodes at random steps; the end-of-run check's at step 0."""
    import facet_trl.training.trainer as trainer_module

    checked = []

    def record(env, policy, steps, velocity, kp):
        env.reset()
        checked.append(env.base_env.core.step_count.clone())
        return {}

    monkeypatch.setattr(trainer_module, "evaluate_scenes", record)
    recipe = load_recipe("facet_teacher", [*TINY, "env.env.num_envs=32", "env.env.random_initial_episode_length=true"])
    trainer = Trainer(recipe, tmp_path / "random_start")
    try:
        assert len(trainer.env.base_env.core.step_count.unique()) >= 5  # the collector reset the training worlds
        trainer.evaluate()
    finally:
        trainer.close()
    assert len(checked) == 1 and not checked[0].any()


@requires_go2
def test_teacher_run_outputs(teacher_run):
    _check_outputs(teacher_run, "facet_teacher")
    frame = pd.read_csv(teacher_run / "metrics.csv")
    for column in ("frames_per_s", "collect_s", "update_s", "episode_return", "episode_length", "loss_critic",
                   "kl_approx", "lr", "lr_mean", "clip_fraction", "entropy", "explained_variance", "estimator_loss",
                   "reward_terms/impedance_vel"):
        assert column in frame, column


def _check_outputs(run, recipe):
    frame = pd.read_csv(run / "metrics.csv")
    assert list(frame["iteration"]) == [1, 2] and (frame["frames"] == [32, 64]).all()
    assert math.isfinite(frame["loss_objective"].iloc[-1])
    assert (run / "curves.png").stat().st_size > 10_000
    assert (run / "config.yaml").is_file() and (run / "eval.json").is_file()
    from facet_trl.training.collection import TrainingEnvFactory

    ckpt_recipe = load_recipe(run / "config.yaml")
    env = TrainingEnvFactory(ckpt_recipe, 2)()
    agent, loaded, ckpt = load_agent_from(run / "checkpoints" / "final.pt", env.observation_spec, env.action_spec)
    assert ckpt["iteration"] == 2 and loaded.stage == ckpt_recipe.stage
    out = env.rollout(3, agent.policy)  # the loaded policy runs
    assert torch.isfinite(out["action"]).all()
    env.close()


class _CtrlCAtIteration2(Trainer):
    def step(self):
        row = super().step()
        if self.iteration == 2:
            self.request_stop()  # what the SIGINT handler does: finish this iteration, save, return
        return row


@requires_go2
@pytest.mark.parametrize("extra", [[], ["estimator_training.ema_rate=0.3"], ["estimator_training.aggregate=2"]],
                         ids=["plain", "averaged_estimator", "aggregated_batches"])
def test_interrupted_and_resumed_run_matches_the_uninterrupted_one(tmp_path, extra):
    recipe = lambda: load_recipe("facet_teacher", [*TINY, "train.iterations=4", "train.checkpoint_every=3",  # noqa: E731
                                                   "evaluation.steps=0", *extra])
    straight = Trainer(recipe(), tmp_path / "straight")
    straight.train()
    straight.close()

    first = _CtrlCAtIteration2(recipe(), tmp_path / "split")
    first.train()
    first.close()
    assert first.iteration == 2 and (tmp_path / "split" / "checkpoints" / "latest.pt").is_file()
    resumed = Trainer(recipe(), tmp_path / "split", resume=True)
    assert resumed.iteration == 2
    resumed.train()
    resumed.close()

    for name, module in straight.agent.modules().items():
        other = resumed.agent.modules()[name].state_dict()
        for key, value in module.state_dict().items():
            assert torch.equal(value, other[key]), (name, key)
    for a, b in zip(straight.estimator.trained.state_dict().values(), resumed.estimator.trained.state_dict().values()):
        assert torch.equal(a, b)
    a, b = pd.read_csv(tmp_path / "straight" / "metrics.csv"), pd.read_csv(tmp_path / "split" / "metrics.csv")
    cols = ["iteration", "frames", "reward", "loss_objective", "loss_critic", "estimator_loss", "episodes_ended"]
    pd.testing.assert_frame_equal(a[cols], b[cols], check_exact=True)
    if "ema_rate" in str(extra):  # the average is what the agent holds, and a run without one cannot resume it
        assert not torch.equal(next(straight.agent.estimator.parameters()), next(straight.estimator.trained.parameters()))
        with pytest.raises(CheckpointError, match="ema_rate differs"):
            Trainer(load_recipe("facet_teacher", [*TINY, "evaluation.steps=0"]), tmp_path / "split", resume=True)
    if "aggregate" in str(extra):  # the kept batch came back with the checkpoint; a run without a window refuses it
        for a, b in zip(straight.estimator.kept, resumed.estimator.kept, strict=True):
            assert (a == b).all()
        with pytest.raises(CheckpointError, match="aggregate differs"):
            Trainer(load_recipe("facet_teacher", [*TINY, "evaluation.steps=0"]), tmp_path / "split", resume=True)


@requires_go2
def test_a_branch_from_a_kept_checkpoint_continues_exactly_and_leaves_the_source(tmp_path, caplog):
    import logging

    from facet_trl.cli import main

    caplog.set_level(logging.INFO, logger="facet_trl")
    source = tmp_path / "facet_teacher"
    assert main(["train", "facet_teacher", *TINY, "train.iterations=4", "train.checkpoint_every=2",
                 "train.keep_checkpoints=true", "evaluation.steps=0", f"train.out_dir={tmp_path}"]) == 0
    kept = sorted(p.name for p in (source / "checkpoints").glob("iter_*.pt"))
    assert kept == ["iter_000002.pt", "iter_000004.pt"]
    before = {name: (source / name).read_bytes() for name in ("metrics.csv", "config.yaml", "checkpoints/latest.pt")}

    branch = tmp_path / "branch"
    args = ["train", "--resume", str(source), "--checkpoint", str(source / "checkpoints" / "iter_000002.pt")]
    assert main([*args, "--branch", str(branch)]) == 0
    assert "iter_000002.pt at iteration 2" in caplog.text  # iterations 3 and 4 ran again
    assert main([*args, "--branch", str(branch)]) == 2  # it holds a run now
    assert main(["train", "--resume", str(source), "--checkpoint", str(tmp_path / "missing.pt")]) == 2
    assert main(["train", "facet_teacher", "--branch", str(tmp_path / "other")]) == 2  # --branch needs --resume

    assert {name: (source / name).read_bytes() for name in before} == before
    a, b = pd.read_csv(source / "metrics.csv"), pd.read_csv(branch / "metrics.csv")
    cols = ["iteration", "frames", "reward", "loss_objective", "loss_critic", "estimator_loss", "episodes_ended"]
    pd.testing.assert_frame_equal(a[cols], b[cols], check_exact=True)
    ours, theirs = (torch.load(run / "checkpoints" / "final.pt", weights_only=False)["modules"] for run in (source, branch))
    for name, state in ours.items():
        for key, value in state.items():
            assert torch.equal(value, theirs[name][key]), (name, key)


@requires_go2
def test_ctrl_c_saves_a_checkpoint_and_exits_cleanly(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    cmd = [sys.executable, "-m", "facet_trl.cli", "train", "facet_teacher", *TINY, "train.iterations=100000",
           "train.checkpoint_every=100000", "evaluation.steps=0", f"train.out_dir={tmp_path}"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=os.environ.copy())
    metrics = tmp_path / "facet_teacher" / "train.log"
    deadline = time.time() + 120
    while time.time() < deadline and not (metrics.is_file() and "training facet_teacher" in metrics.read_text()):
        time.sleep(0.5)
    time.sleep(3.0)  # a few iterations
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0, out
    ckpt = torch.load(tmp_path / "facet_teacher" / "checkpoints" / "latest.pt", weights_only=False)
    assert 1 <= ckpt["iteration"] < 100000
    assert len(pd.read_csv(tmp_path / "facet_teacher" / "metrics.csv")) == ckpt["iteration"]
    assert "--resume" in out


@requires_go2
def test_student_without_teacher_checkpoint_is_refused(tmp_path):
    with pytest.raises(CheckpointError, match=r"teacher checkpoint .*missing\.pt.* does not exist"):
        Trainer(load_recipe("facet_student", [*TINY, *STUDENT_TINY, f"train.teacher_checkpoint={tmp_path / 'missing.pt'}"]),
                tmp_path)
    assert main(["train", "facet_student", *TINY, *STUDENT_TINY, f"train.out_dir={tmp_path}",
                 f"train.teacher_checkpoint={tmp_path / 'missing.pt'}"]) == 2


@requires_go2
def test_a_fine_tune_starts_from_the_init_checkpoint_with_fresh_optimisers(tmp_path, teacher_run, student_run):
    source = teacher_run / "checkpoints" / "final.pt"
    stored = torch.load(source, weights_only=False)["modules"]
    trainer = Trainer(load_recipe("facet_teacher", [*TINY, f"train.init_checkpoint={source}"]), tmp_path / "tune")
    for name, module in trainer.agent.modules().items():  # the networks and their normalisers, before any update
        for key, value in module.state_dict().items():
            assert torch.equal(value, stored[name][key]), f"{name}.{key}"
    assert trainer.iteration == 0 and not trainer.ppo.optimizer.state
    trainer.train()
    trainer.close()
    tuned = torch.load(tmp_path / "tune" / "checkpoints" / "final.pt", weights_only=False)
    assert tuned["iteration"] == 2
    changed = [k for k, v in tuned["modules"]["actor"].items() if not torch.equal(v, stored["actor"][k])]
    assert any(k.endswith("weight") for k in changed), changed  # trained on from there

    with pytest.raises(CheckpointError, match=r"'student' checkpoint, this recipe's stage is 'teacher'"):
        Trainer(load_recipe("facet_teacher", [*TINY, f"train.init_checkpoint={student_run / 'checkpoints' / 'final.pt'}"]),
                tmp_path / "wrong")
    with pytest.raises(CheckpointError, match=r"missing\.pt.* does not exist"):
        Trainer(load_recipe("facet_teacher", [*TINY, f"train.init_checkpoint={tmp_path / 'missing.pt'}"]), tmp_path / "x")
    with pytest.raises(ConfigError, match="init_checkpoint is for stages"):
        load_recipe("facet_student", [f"train.init_checkpoint={source}"])
    # the refused trainers left no log handler on the package logger (their train.log would get every later line)
    handlers = [h for h in logging.getLogger("facet_trl").handlers if isinstance(h, logging.FileHandler)]
    assert not [h for h in handlers if str(tmp_path) in h.baseFilename], handlers


def test_unknown_or_mistyped_recipe_keys_are_named():
    with pytest.raises(ConfigError, match=r"unknown key 'ppo\.lrr'"):
        load_recipe("facet_teacher", ["ppo.lrr=1e-3"])
    with pytest.raises(ConfigError, match=r"train\.iterations"):
        load_recipe("facet_teacher", ["train.iterations=many"])
    with pytest.raises(ConfigError, match="unknown recipe 'nope'"):
        load_recipe("nope")
    with pytest.raises(ConfigError, match="not key=value"):
        load_recipe("facet_teacher", ["ppo.lr"])
    with pytest.raises(ConfigError, match=r"estimator_training\.ema_rate must be in \[0, 1\]"):
        load_recipe("facet_student", ["estimator_training.ema_rate=1.5"])
    with pytest.raises(ConfigError, match=r"estimator_training needs .* aggregate >= 1"):
        load_recipe("facet_student", ["estimator_training.aggregate=0"])
    assert main(["train", "facet_teacher", "ppo.lrr=1e-3"]) == 2


@requires_go2
def test_nan_loss_stops_and_keeps_the_last_good_checkpoint(tmp_path):
    trainer = Trainer(load_recipe("facet_teacher", [*TINY, "train.iterations=3"]), tmp_path / "nan")
    trainer.train()  # writes latest.pt at iteration 3
    good = torch.load(tmp_path / "nan" / "checkpoints" / "latest.pt", weights_only=False)
    trainer.recipe.train.iterations = 5
    with torch.no_grad():
        next(trainer.agent.critic.parameters()).fill_(float("nan"))
    with pytest.raises(TrainingStopped, match=r"non-finite PPO loss.* at iteration 4; the last good checkpoint is .*latest\.pt"):
        trainer.train()
    trainer.close()
    kept = torch.load(tmp_path / "nan" / "checkpoints" / "latest.pt", weights_only=False)
    assert kept["iteration"] == good["iteration"] == 3


@requires_go2
def test_multi_process_collector_runs_the_updated_policy(tmp_path):
    recipe = load_recipe("facet_teacher", [*TINY, "collector.kind=multi", "collector.workers=2", "evaluation.steps=0"])
    trainer = Trainer(recipe, tmp_path / "multi")
    try:
        trainer.step()  # collect + update: the workers must now run the updated weights and normalisers
        batch = next(trainer._batches)
        assert batch.shape == (8, 4)
        loc = trainer.agent.actor.module[0](batch.select(*trainer.agent.actor.in_keys).clone())["loc"]
        torch.testing.assert_close(batch["loc"], loc, rtol=1e-5, atol=1e-5)
    finally:
        trainer.close()


@requires_go2
def test_student_adapt_iterations_train_the_estimator_alone(tmp_path, teacher_run):
    recipe = load_recipe("facet_student", [*TINY, "train.iterations=3", "evaluation.steps=0",
                                           f"train.teacher_checkpoint={teacher_run / 'checkpoints' / 'final.pt'}",
                                           "estimator_training.adapt_iterations=1", "estimator_training.teacher_rollout_iterations=0",
                                           "estimator_training.action_weight=1.0", "estimator_training.reference_weight=1.0",
                                           "estimator_training.reference_quantity=lag"])
    trainer = Trainer(recipe, tmp_path / "adapt")
    params = lambda net: [p.detach().clone() for p in net.parameters()]  # noqa: E731
    try:
        actor, critic, estimator = (params(n) for n in (trainer.agent.actor, trainer.agent.critic, trainer.agent.estimator))
        row = trainer.step()  # adapt: no PPO
        assert "loss_objective" not in row and row["estimator_action_loss"] > 0
        # the collected batch carries the reference model's and the robot's state the reference term probes the latent for
        assert row["estimator_reference_loss"] > 0
        torch.testing.assert_close(row["estimator_loss"], row["estimator_latent_loss"] + row["estimator_action_loss"]
                                   + row["estimator_reference_loss"], rtol=1e-4, atol=1e-6)
        assert all(torch.equal(a, b) for a, b in zip(actor, params(trainer.agent.actor)))
        assert all(torch.equal(a, b) for a, b in zip(critic, params(trainer.agent.critic)))
        assert not all(torch.equal(a, b) for a, b in zip(estimator, params(trainer.agent.estimator)))
        row = trainer.step()  # fine-tuning: PPO on the actor
        assert math.isfinite(row["loss_objective"])
        assert not all(torch.equal(a, b) for a, b in zip(actor, params(trainer.agent.actor)))
        trainer.log.flush()
    finally:
        trainer.close()
    frame = pd.read_csv(tmp_path / "adapt" / "metrics.csv")
    assert math.isnan(frame["loss_objective"].iloc[0]) and math.isfinite(frame["loss_objective"].iloc[1])


def test_a_frozen_estimator_stays_the_teachers_while_ppo_trains_the_actor(tmp_path, teacher_run):
    teacher = teacher_run / "checkpoints" / "final.pt"
    common = [*TINY, "train.iterations=2", "evaluation.steps=0", f"train.teacher_checkpoint={teacher}",
              "model.estimator.history_keys=[policy]", "estimator_training.adapt_iterations=0",
              "estimator_training.teacher_rollout_iterations=0"]
    teacher_estimator = torch.load(teacher, weights_only=False)["modules"]["estimator"]
    changed = {}
    for frozen in (True, False):
        trainer = Trainer(load_recipe("facet_student", [*common, f"estimator_training.frozen={frozen}"]),
                          tmp_path / f"frozen_{frozen}")
        try:
            actor = [p.detach().clone() for p in trainer.agent.actor.parameters()]
            rows = [trainer.step() for _ in range(2)]
            assert all(math.isfinite(r["loss_objective"]) for r in rows)
            assert not all(torch.equal(a, b) for a, b in zip(actor, trainer.agent.actor.parameters()))
            assert ("estimator_loss" in rows[0]) is not frozen
            path = trainer.save("final.pt")
        finally:
            trainer.close()
        saved = torch.load(path, weights_only=False)
        assert ("estimator" in saved["optimizers"]) is not frozen
        if frozen:  # a branch that trains the frozen run's estimator alone (DAgger on the student's rollouts)
            branch = Trainer(load_recipe("facet_student", [*common[:-2], "train.iterations=3",
                                                           "estimator_training.adapt_iterations=3"]),
                             tmp_path / "frozen_True", resume=True, resume_from=path)
            try:
                actor = {k: v.clone() for k, v in branch.agent.actor.state_dict().items()}
                row = branch.step()
                assert math.isfinite(row["estimator_loss"]) and "loss_objective" not in row
                assert all(torch.equal(v, branch.agent.actor.state_dict()[k]) for k, v in actor.items())
                assert any(not torch.equal(v, branch.agent.estimator.state_dict()[k])
                           for k, v in saved["modules"]["estimator"].items() if v.is_floating_point())
            finally:
                branch.close()
        changed[frozen] = any(not torch.equal(v, saved["modules"]["estimator"][k])
                              for k, v in teacher_estimator.items() if v.is_floating_point())
    assert changed == {True: False, False: True}  # frozen: bit for bit the teacher's; otherwise it trained
    with pytest.raises(ConfigError, match="a new estimator has to be trained"):  # the teacher's reads other inputs
        Trainer(load_recipe("facet_student", [*common[:-3], "estimator_training.frozen=true"]), tmp_path / "new")


def test_a_new_estimator_frozen_after_its_phase_trains_there_alone(tmp_path, teacher_run):
    """frozen with adapt_iterations: a new estimator (other inputs than the teacher's) trains in the estimator-only
    phase, then stays bit for bit the same, normalisers included, while PPO trains the actor."""
    teacher = teacher_run / "checkpoints" / "final.pt"
    recipe = load_recipe("facet_student", [*TINY, "train.iterations=3", "evaluation.steps=0",
                                           f"train.teacher_checkpoint={teacher}", "estimator_training.frozen=true",
                                           "estimator_training.adapt_iterations=1",
                                           "estimator_training.teacher_rollout_iterations=0"])
    trainer = Trainer(recipe, tmp_path / "frozen_after")
    try:
        assert trainer.fresh_estimator
        estimator = trainer.agent.estimator
        start = {k: v.clone() for k, v in estimator.state_dict().items()}
        first = trainer.step()  # the estimator alone
        assert len(trainer.estimator.kept_state()) == 1  # aggregate 8: the batch it trained on, kept
        after_phase = {k: v.clone() for k, v in estimator.state_dict().items()}
        actor = [p.detach().clone() for p in trainer.agent.actor.parameters()]
        later = [trainer.step() for _ in range(2)]  # PPO, the estimator held fixed
        assert "estimator_loss" in first and not any("estimator_loss" in r for r in later)
        assert any(not torch.equal(start[k], v) for k, v in after_phase.items() if v.is_floating_point())
        assert all(torch.equal(after_phase[k], v) for k, v in estimator.state_dict().items() if not k.endswith("frozen"))
        assert any(k.endswith("normalizer.mean") for k in after_phase)  # its statistics were among those compared
        assert not all(torch.equal(a, b) for a, b in zip(actor, trainer.agent.actor.parameters()))
        assert trainer.estimator.kept_state() == []  # never trained on again: not carried in the checkpoints
    finally:
        trainer.close()


def test_the_teacher_anchor_pulls_the_students_actions_toward_the_teachers(tmp_path, teacher_run):
    common = [*TINY, "env.env.num_envs=64", "ppo.steps_per_env=8", "train.iterations=6", "evaluation.steps=0",
              f"train.teacher_checkpoint={teacher_run / 'checkpoints' / 'final.pt'}",
              "model.estimator.history_keys=[policy]", "estimator_training.adapt_iterations=0",
              "estimator_training.teacher_rollout_iterations=0", "estimator_training.frozen=true",
              "ppo.lr_schedule=fixed", "ppo.lr=3e-4"]
    ratio = {}
    for weight in (0.0, 50.0):
        trainer = Trainer(load_recipe("facet_student", [*common, f"ppo.teacher_action_weight={weight}"]),
                          tmp_path / f"anchor_{weight:g}")
        try:
            agent = trainer.agent
            anchor = TeacherAnchor(actor_mean(agent.actor), actor_mean(agent.teacher), agent.encoder)
            probe = trainer._collect()  # one batch of the student's rollouts, held fixed
            probe.set(anchor.target_key, anchor.targets(probe))
            with torch.no_grad():
                before = float(anchor.loss(probe))
            rows = [trainer.step() for _ in range(6)]
            with torch.no_grad():
                after = float(anchor.loss(probe))
        finally:
            trainer.close()
        assert ("teacher_action_loss" in rows[0]) is (weight > 0)
        assert before > 0
        ratio[weight] = after / before
    # on a batch it never trained on, the anchor brought the actions toward the teacher's; PPO alone took them away
    assert ratio[50.0] < 0.5 and ratio[0.0] > 1.0, ratio
    with pytest.raises(ConfigError, match="teacher_action_weight pulls a student's actions toward its teacher's"):
        load_recipe("facet_teacher", ["ppo.teacher_action_weight=1.0"])
    with pytest.raises(ConfigError, match="teacher_action_weight must be >= 0"):
        load_recipe("facet_student", ["train.teacher_checkpoint=x.pt", "ppo.teacher_action_weight=-1"])


def test_adapt_and_action_matching_are_student_settings():
    with pytest.raises(ConfigError, match="adapt_iterations are for stage 'student'"):
        load_recipe("facet_teacher", ["estimator_training.adapt_iterations=5"])
    with pytest.raises(ConfigError, match=r"adapt_iterations \(300\) is more than train.iterations \(250\)"):
        load_recipe("facet_student", ["train.teacher_checkpoint=x.pt", "train.iterations=250",
                                      "estimator_training.adapt_iterations=300"])
    with pytest.raises(ConfigError, match=r"teacher_rollout_iterations \(20\) must be <= adapt_iterations \(10\)"):
        load_recipe("facet_student", ["train.teacher_checkpoint=x.pt", "estimator_training.adapt_iterations=10",
                                      "estimator_training.teacher_rollout_iterations=20"])
    with pytest.raises(ConfigError, match="frozen holds the estimator fixed under PPO: it excludes ema_rate"):
        load_recipe("facet_student", ["train.teacher_checkpoint=x.pt", "estimator_training.frozen=true",
                                      "estimator_training.ema_rate=0.04"])
    with pytest.raises(ConfigError, match="frozen keeps a teacher's estimator through a student's PPO"):
        load_recipe("facet_teacher", ["estimator_training.frozen=true"])
    with pytest.raises(ConfigError, match="reference_weight probes the teacher's latent"):
        load_recipe("facet_teacher", ["estimator_training.reference_weight=1.0"])
    with pytest.raises(ConfigError, match=r"reference_weight, adapt_iterations .* must be >= 0"):
        load_recipe("facet_student", ["train.teacher_checkpoint=x.pt", "estimator_training.reference_weight=-1"])
    with pytest.raises(ConfigError, match="reference_quantity"):
        load_recipe("facet_student", ["train.teacher_checkpoint=x.pt", "estimator_training.reference_quantity=offsets"])


@requires_go2
def test_student_with_a_new_estimator_collects_with_the_teacher_first(tmp_path, teacher_run):
    recipe = load_recipe("facet_student", [*TINY, "train.iterations=3", "evaluation.steps=0",
                                           f"train.teacher_checkpoint={teacher_run / 'checkpoints' / 'final.pt'}",
                                           "model.estimator.history_keys=[policy,command]",
                                           "estimator_training.adapt_iterations=2",
                                           "estimator_training.teacher_rollout_iterations=1"])
    trainer = Trainer(recipe, tmp_path / "dagger")
    agent = trainer.agent
    try:
        assert "command" in agent.estimator.in_keys  # a new estimator, its statistics still learning
        frozen = {id(net): bool(net.normalizer.frozen) for net, _ in trainer.normalized}
        assert not frozen[id(agent.estimator.module[0].module)]
        assert frozen[id(agent.actor.module[0].module[0].module)]
        seen, update = [], trainer.estimator.update
        trainer.estimator.update = lambda batch: (seen.append(batch.clone()), update(batch))[1]
        means = []
        for _ in range(2):  # adapt iterations: the actor does not change
            trainer.step()
            batch = seen[-1]
            inputs = batch.select(*agent.teacher.in_keys, *agent.actor.in_keys).clone()
            means.append((batch["loc"], agent.teacher(inputs.clone())["loc"], agent.actor(inputs.clone())["loc"]))
        loc, teacher, _ = means[0]
        torch.testing.assert_close(loc, teacher)  # iteration 1: the teacher collected
        loc, teacher, student = means[1]
        assert not torch.allclose(loc, teacher) and torch.allclose(loc, student, atol=1e-5)
        assert math.isfinite(trainer.step()["loss_objective"])  # then PPO
        trainer.save("final.pt")
    finally:
        trainer.close()
    env_recipe = load_recipe(tmp_path / "dagger" / "config.yaml")
    from facet_trl.training.collection import TrainingEnvFactory

    env = TrainingEnvFactory(env_recipe, 2)()
    loaded, _, _ = load_agent_from(tmp_path / "dagger" / "checkpoints" / "final.pt", env.observation_spec, env.action_spec)
    assert loaded.teacher is None and "command" in loaded.estimator.in_keys
    assert torch.isfinite(env.rollout(3, loaded.policy)["action"]).all()
    env.close()
    # PPO from the start on a new, untrained estimator is refused, naming the two ways out
    with pytest.raises(ConfigError, match=r"needs an estimator-only phase before PPO .*\(facet_teacher_roa\)"):
        Trainer(load_recipe("facet_student", [*TINY, f"train.teacher_checkpoint={teacher_run / 'checkpoints' / 'final.pt'}",
                                              "estimator_training.adapt_iterations=0"]), tmp_path / "refused")


@requires_go2
def test_multi_process_workers_follow_the_switch_from_teacher_to_student(tmp_path, teacher_run):
    recipe = load_recipe("facet_student", [*TINY, "train.iterations=3", "evaluation.steps=0", "collector.kind=multi",
                                           "collector.workers=2", *STUDENT_TINY, "estimator_training.adapt_iterations=2",
                                           f"train.teacher_checkpoint={teacher_run / 'checkpoints' / 'final.pt'}"])
    trainer = Trainer(recipe, tmp_path / "multi_switch")
    agent = trainer.agent
    seen, update = [], trainer.estimator.update
    trainer.estimator.update = lambda batch: (seen.append(batch.clone()), update(batch))[1]
    try:
        for who in (agent.teacher, agent.actor):  # iteration 1 by the teacher, 2 by the student (both adapt: no PPO)
            trainer.step()
            inputs = seen[-1].select(*agent.teacher.in_keys, *agent.actor.in_keys).clone()
            torch.testing.assert_close(seen[-1]["loc"], who(inputs)["loc"], rtol=1e-5, atol=1e-5)
    finally:
        trainer.close()


@requires_go2
@pytest.mark.parametrize("recipe", ["robust", "vanilla"])
def test_velocity_baselines_read_the_velocity_command(recipe):
    # the released velocity policies' input; FACET's 27-d impedance command holds no target velocity outright
    recipe = load_recipe(recipe)
    model = recipe.model
    assert model.actor_keys[0] == "command_vel" and "command_vel" in model.critic_keys
    # ... and the true base velocity (the authors' baselines estimate it): the `vel` group is exactly that
    assert "vel" in model.actor_keys
    env = make_facet_env(dataclasses.replace(recipe.env, env=dataclasses.replace(recipe.env.env, num_envs=2)))
    td = env.rollout(3)
    torch.testing.assert_close(td["next", "vel"], torch.cat([td["next", "base_lin_vel_b"], td["next", "base_ang_vel_b"]], -1))


def test_estimator_every_second_batch_and_the_plot_keeps_its_curve(tmp_path):
    trainer = Trainer(load_recipe("facet_teacher", [*TINY, "train.iterations=4", "evaluation.steps=0",
                                                    "estimator_training.every=2"]), tmp_path / "every")
    params = lambda: [p.detach().clone() for p in trainer.agent.estimator.parameters()]  # noqa: E731
    try:
        changed = []
        for _ in range(4):
            before = params()
            row = trainer.step()
            changed.append(not all(torch.equal(a, b) for a, b in zip(before, params())))
            assert ("estimator_loss" in row) == changed[-1]
        assert changed == [True, False, True, False]
        trainer.log.flush()
        plot = trainer.plot()
    finally:
        trainer.close()
    frame = pd.read_csv(tmp_path / "every" / "metrics.csv")
    assert frame["estimator_loss"].isna().tolist() == [False, True, False, True]
    assert plot is not None and plot.stat().st_size > 0


def test_compiled_networks_give_the_eager_losses(tmp_path, caplog):
    rows = []
    caplog.set_level("INFO", logger="facet_trl")
    for compiled in (False, True):
        trainer = Trainer(load_recipe("facet_teacher", [*TINY, "evaluation.steps=0", f"train.compile={compiled}"]),
                          tmp_path / f"compile_{compiled}")
        try:
            rows.append(trainer.step())
            state = {k: v.clone() for k, v in trainer.agent.actor.state_dict().items()}
        finally:
            trainer.close()
        rows[-1]["actor_keys"] = sorted(state)  # compiling in place keeps the parameter names
    eager, compiled = rows
    assert "compiling 4 networks" in caplog.text  # actor, critic, privileged encoder, estimator features
    assert eager["actor_keys"] == compiled["actor_keys"]
    for key in ("loss_objective", "loss_critic", "estimator_loss", "explained_variance"):
        assert compiled[key] == pytest.approx(eager[key], rel=1e-3, abs=1e-5), key
