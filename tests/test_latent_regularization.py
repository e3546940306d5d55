"""ROA: the teacher's PPO loss pulls its privileged latent toward the estimator's estimate (and, in action
space, its actions on the two together); a teacher's fine-tune can start its estimator from another
checkpoint (a student's)."""

import pytest
import torch
from conftest import TINY, requires_go2

from facet_trl.config import ConfigError
from facet_trl.modules import actor_mean, mean_action_on
from facet_trl.training import Trainer, load_recipe
from facet_trl.training.losses import masked_mse
from facet_trl.training.ppo import PPOConfig

STUDENT_INPUTS = "model.estimator.history_keys=[policy,command]"


def test_the_weight_ramps_up_over_its_share_of_the_run():
    cfg = PPOConfig(latent_reg=2.0, latent_reg_ramp=0.25)
    assert [cfg.latent_reg_at(p) for p in (0.0, 0.125, 0.25, 0.9)] == [0.0, 1.0, 2.0, 2.0]
    assert PPOConfig(latent_reg=2.0).latent_reg_at(0.0) == 2.0
    assert PPOConfig(action_reg=3.0, latent_reg_ramp=0.5).ramp_at(0.25) == 0.5  # the action term's weight: 1.5
    with pytest.raises(ConfigError, match="latent_reg and action_reg must be >= 0"):
        PPOConfig(latent_reg=-1.0)
    with pytest.raises(ConfigError, match="latent_reg and action_reg must be >= 0"):
        PPOConfig(action_reg=-1.0)


def test_latent_reg_and_init_estimator_are_a_teachers_settings():
    with pytest.raises(ConfigError, match=r"ppo.latent_reg .* not 'student'"):
        load_recipe("facet_student", ["train.teacher_checkpoint=x.pt", "ppo.latent_reg=1.0"])
    with pytest.raises(ConfigError, match=r"ppo.latent_reg .* not 'ppo'"):
        load_recipe("robust", ["ppo.latent_reg=1.0"])
    with pytest.raises(ConfigError, match=r"ppo.action_reg .* not 'student'"):
        load_recipe("facet_student", ["train.teacher_checkpoint=x.pt", "ppo.action_reg=1.0"])
    with pytest.raises(ConfigError, match="init_estimator is for a teacher's fine-tune"):
        load_recipe("facet_teacher", ["train.init_estimator=x.pt"])


def _gaps(trainer, batch):
    """The encoder latent's MSE to the recorded estimate on ``batch`` and the actor's mean actions' MSE on the
    two (what the regularisers minimise)."""
    flat = batch.reshape(-1)
    encoder, mean = trainer.agent.encoder, actor_mean(trainer.agent.actor)
    valid = ~flat["is_init"]
    with torch.no_grad():
        latent = encoder(flat.select(*encoder.in_keys).clone(False))["priv_latent"]
        act = [mean_action_on(mean.module, mean.in_keys, flat, "priv_latent", z) for z in (latent, flat["priv_estimate"])]
    return torch.tensor([float(masked_mse(latent, flat["priv_estimate"], valid)), float(masked_mse(*act, valid))])


@requires_go2
def test_a_teacher_fine_tune_takes_the_students_estimator_and_the_regulariser_closes_the_gap(
        tmp_path, teacher_run, student_run):
    teacher, student = (run / "checkpoints" / "final.pt" for run in (teacher_run, student_run))
    init = [*TINY, f"train.init_checkpoint={teacher}", f"train.init_estimator={student}", STUDENT_INPUTS,
            "env.env.num_envs=32", "ppo.steps_per_env=8"]
    stored_t = torch.load(teacher, weights_only=False)["modules"]
    stored_s = torch.load(student, weights_only=False)["modules"]
    gaps = {}
    for reg in ("none", "latent_reg", "action_reg"):
        torch.manual_seed(0)
        weights = [] if reg == "none" else [f"ppo.{reg}=50.0"]
        trainer = Trainer(load_recipe("facet_teacher", [*init, *weights]), tmp_path / reg)
        try:
            for name, stored in (("estimator", stored_s["estimator"]), ("encoder", stored_t["encoder"]),
                                 ("actor", stored_t["actor"])):
                for key, value in getattr(trainer.agent, name).state_dict().items():
                    assert torch.equal(value, stored[key]), f"{name}.{key}"
            batch = trainer._collect()
            before = _gaps(trainer, batch)
            metrics = trainer.ppo.update(batch.clone())
            gaps[reg] = _gaps(trainer, batch) / before
        finally:
            trainer.close()
        assert ("latent_reg_loss" in metrics) == (reg != "none")
        assert ("action_reg_loss" in metrics) == (reg == "action_reg")
    # the same batch and start: with the regulariser the latent moves toward the estimate, without it it does not;
    # the action term brings the actor's actions on the two together
    assert gaps["latent_reg"][0] < 0.8 and gaps["latent_reg"][0] < gaps["none"][0] - 0.1, gaps
    assert gaps["action_reg"][1] < 0.8 and gaps["action_reg"][1] < gaps["none"][1] - 0.1, gaps

    with pytest.raises(ConfigError, match=r"differs in history_keys \['policy', 'command'\] \(this recipe: \['policy'\]\)"):
        Trainer(load_recipe("facet_teacher", [*TINY, f"train.init_checkpoint={teacher}",
                                              f"train.init_estimator={student}"]), tmp_path / "mismatch")
